//! Phase 1: exterior orientations and points with their starting values (module docs of
//! [`super`]).

use super::problem::Setup;
use crate::adjust::{DerivedQuantities, Manifold, ParamId, Problem, SubsetManifold};
use crate::block::tables::PointKind;
use crate::error::{Error, Location, Result};
use crate::frames::rotation::body_frd_from_body_flu;
use crate::frames::OmegaPhiKappa;
use crate::model::attitude::ExteriorOrientationManifold;
use crate::model::rotation_derivatives::EoRotation;
use nalgebra::{Matrix3, Vector3};
use std::sync::Arc;

/// The EO and point blocks, with the starting projection centre and R_c^l of each image.
pub(super) struct Starts {
    pub eo: Vec<ParamId>,
    pub points: Vec<ParamId>,
}

/// The normal equations of a least-squares intersection of rays, Σ (I − d dᵀ) P =
/// Σ (I − d dᵀ) X, summed ray by ray (origin X, unit direction d).
#[derive(Clone, Copy)]
struct Intersection {
    a: Matrix3<f64>,
    b: Vector3<f64>,
}

impl Intersection {
    fn new() -> Self {
        Intersection {
            a: Matrix3::zeros(),
            b: Vector3::zeros(),
        }
    }

    fn add_ray(&mut self, x: &Vector3<f64>, d: &Vector3<f64>) {
        let p = Matrix3::identity() - d * d.transpose();
        self.a += p;
        self.b += p * x;
    }

    /// The point nearest to the rays, when they determine one.
    fn point(&self) -> Option<Vector3<f64>> {
        self.a.try_inverse().map(|ai| ai * self.b)
    }
}

/// Image `i` has no attitude (neither in its control nor in an EO observation): allowed
/// when nothing needs one — no image measurements, a zero lever arm and nodal distance
/// that is not estimated; its angles are then held, not solved.
fn no_attitude(setup: &Setup, i: usize, measured: bool) -> Result<()> {
    let data = setup.data;
    let e = &data.exposures[i];
    let why = if measured {
        Some("it has image measurements (syncal does not resect a starting attitude)")
    } else if setup.lever_and_nodal_m[setup.cam_of[i]].norm() > 0.0
        || setup.project.adjustment.estimate_lever_arm
    {
        Some("the lever arm (or nodal distance) is applied with the attitude: set it to 0 and estimate_lever_arm = false, or give attitudes")
    } else {
        None
    };
    match why {
        None => Ok(()),
        Some(w) => Err(Error::input(
            Location::line(&setup.project.files.exposures, e.line),
            "heading_deg",
            format!(
                "image '{}' has no attitude, neither in its control nor in an EO observation, and needs one: {w}",
                data.images[i].image_id
            ),
        )),
    }
}

/// Adds one EO block per image (from the control) and one eliminable block per point.
pub(super) fn add_blocks(setup: &Setup, prob: &mut Problem) -> Result<Starts> {
    let data = setup.data;
    let mut eo = Vec::with_capacity(data.images.len());
    let mut centre_and_rotation = Vec::with_capacity(data.images.len());
    let rotation: Arc<dyn DerivedQuantities> = Arc::new(EoRotation);
    let on_so3: Arc<dyn Manifold> = Arc::new(ExteriorOrientationManifold);
    let mut measured = vec![false; data.images.len()];
    for m in &data.measurements {
        measured[m.image] = true;
    }
    for (i, im) in data.images.iter().enumerate() {
        let e = &data.exposures[i];
        let c = setup.cam_of[i];
        let eo_attitude = data.eo_observations[i]
            .filter(|o| o.attitude)
            .map(|o| OmegaPhiKappa::new(o.values[3], o.values[4], o.values[5]).matrix());
        let map_from_camera = match (e.attitude, eo_attitude) {
            (Some(att), _) => {
                setup.map_from_nav(i)
                    * att.nav_from_body()
                    * body_frd_from_body_flu()
                    * setup.body_from_camera0[c]
            }
            (None, Some(r)) => r,
            (None, None) => {
                no_attitude(setup, i, measured[i])?;
                Matrix3::identity()
            }
        };
        let x = e.position_map_m - map_from_camera * setup.lever_and_nodal_m[c];
        let g = OmegaPhiKappa::from_matrix(&map_from_camera);
        let id = prob.add_block(
            format!("EO {}", im.image_id),
            &[x[0], x[1], x[2], g.omega_rad, g.phi_rad, g.kappa_rad],
        )?;
        // R(ω, φ, κ) and its derivatives computed once per image for its observations.
        prob.set_derive(id, rotation.clone())?;
        if e.attitude.is_none() && eo_attitude.is_none() {
            // Nothing observes the attitude: it is held, not solved.
            prob.set_manifold(id, Arc::new(SubsetManifold::new(6, &[3, 4, 5])?))?;
        } else {
            // The attitude steps on SO(3) (crate::model::attitude).
            prob.set_manifold(id, on_so3.clone())?;
        }
        eo.push(id);
        centre_and_rotation.push((x, map_from_camera));
    }
    // Points: surveyed values for GCPs, intersection for the others.
    let mut rays = vec![Intersection::new(); data.points.len()];
    for m in &data.measurements {
        let (x, r) = centre_and_rotation[m.image];
        let cam = setup.camera(m.image);
        let d = r * Vector3::new(m.x_mm - cam.x0_mm, m.y_mm - cam.y0_mm, -cam.c_mm);
        rays[m.point].add_ray(&x, &d.normalize());
    }
    let mut starts = Vec::with_capacity(data.points.len());
    for (k, p) in data.points.iter().enumerate() {
        starts.push(match (p.kind, p.coords_m) {
            (PointKind::Gcp, Some(c)) => Vector3::from(c),
            _ => rays[k].point().ok_or_else(|| {
                Error::input(
                    Location::line(&data.points_path, p.line),
                    "point_id",
                    format!("the rays of point '{}' do not intersect", p.point_id),
                )
            })?,
        });
    }
    // The blocks in the order the measurements take the points (by first image: see
    // `BlockData::measurements`), so that the adjustment, which visits the points in that
    // order, finds them one after the other in memory.
    let mut points = vec![ParamId(usize::MAX); data.points.len()];
    let in_order = data.measurements.iter().map(|m| m.point);
    for k in in_order.chain(0..data.points.len()) {
        if points[k] != ParamId(usize::MAX) {
            continue;
        }
        let (p, start) = (&data.points[k], starts[k]);
        let id = prob.add_block(
            format!("point {}", p.point_id),
            &[start[0], start[1], start[2]],
        )?;
        prob.set_eliminable(id, true)?;
        points[k] = id;
    }
    Ok(Starts { eo, points })
}
