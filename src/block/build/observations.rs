//! Phases 3 and 5: the photogrammetric observations (image coordinates, ground control,
//! EO observations) and the priors; and the [`Observer`] that adds every observation
//! block together with what it is (module docs of [`super`]).

use super::calibration::Calibration;
use super::problem::{ObservationKind, PriorKind, Setup};
use super::start::Starts;
use crate::adjust::{Model, Noise, ParamId, Problem};
use crate::block::tables::PointKind;
use crate::error::{Error, Result};
use crate::model::aerial::{EoObservation, PointObservation, VelocityObservation};
use crate::model::attitude::attitude_sigmas;
use crate::model::collinearity::{Collinearity, CollinearitySelfCal};
use smallvec::SmallVec;
use std::sync::Arc;

/// The problem being built and the kind of each of its observation blocks, kept in step.
pub(super) struct Observer {
    pub problem: Problem,
    obs: Vec<ObservationKind>,
}

impl Observer {
    pub fn new(problem: Problem) -> Observer {
        Observer {
            problem,
            obs: Vec::new(),
        }
    }

    /// Adds one observation: its residual with the given standard deviations, tagged with
    /// its index in the kinds, and its kind at that index.
    pub fn observe(
        &mut self,
        group: &str,
        model: Arc<dyn Model>,
        sigmas: &[f64],
        params: &[ParamId],
        kind: ObservationKind,
    ) -> Result<()> {
        self.problem
            .add_residual_sigmas(group, self.obs.len() as u64, model, sigmas, params)?;
        self.obs.push(kind);
        Ok(())
    }

    /// A prior on a block, recorded as an observation of kind [`ObservationKind::Prior`].
    fn prior(&mut self, id: ParamId, p: Prior<'_>, what: String) -> Result<()> {
        self.problem
            .add_prior(id, p.value, &Noise::Sigmas(p.sigma.to_vec()))?;
        self.obs.push(ObservationKind::Prior(Box::new(PriorKind {
            what,
            components: p.components,
            unit: p.unit,
        })));
        Ok(())
    }

    /// The velocity nuisance block of image `i` with its direct observation (eqs. 3, 7).
    pub fn velocity_block(
        &mut self,
        setup: &Setup,
        i: usize,
        sigma_mps: [f64; 3],
    ) -> Result<ParamId> {
        let data = setup.data;
        let v = data.exposures[i].velocity_map_mps;
        let v = [v[0], v[1], v[2]];
        let vid = self
            .problem
            .add_block(format!("velocity {}", data.images[i].image_id), &v)?;
        // Coupled only to its image's control: eliminated with the points, it leaves the
        // reduced system 6 instead of 9 unknowns per image.
        self.problem.set_eliminable(vid, true)?;
        self.observe(
            "INS/GPS velocity",
            Arc::new(VelocityObservation { observed_mps: v }),
            &sigma_mps,
            &[vid],
            ObservationKind::Velocity { image: i },
        )?;
        Ok(vid)
    }

    /// Image coordinates, ground control and EO observations.
    pub fn add_photogrammetry(
        &mut self,
        setup: &Setup,
        starts: &Starts,
        cal: &Calibration,
    ) -> Result<()> {
        let data = setup.data;
        let si = setup.project.sigmas.image_mm;
        // The image observations, with the aerial control's (a few per image) to come.
        let expected = data.measurements.len() + data.points.len() + 4 * data.images.len();
        self.problem.reserve_residuals(expected);
        self.obs.reserve(expected);
        for m in &data.measurements {
            let cam = setup.camera(m.image);
            let (model, params): (Arc<dyn Model>, SmallVec<[ParamId; 4]>) =
                match cal.self_cal.get(setup.cam_of[m.image]) {
                    Some(&(io, di)) => (
                        Arc::new(CollinearitySelfCal {
                            x_mm: m.x_mm,
                            y_mm: m.y_mm,
                        }),
                        SmallVec::from_slice(&[starts.eo[m.image], starts.points[m.point], io, di]),
                    ),
                    None => (
                        Arc::new(Collinearity {
                            x_mm: m.x_mm,
                            y_mm: m.y_mm,
                            c_mm: cam.c_mm,
                            x0_mm: cam.x0_mm,
                            y0_mm: cam.y0_mm,
                        }),
                        SmallVec::from_slice(&[starts.eo[m.image], starts.points[m.point]]),
                    ),
                };
            let kind = ObservationKind::Image {
                image: m.image,
                point: m.point,
                line: m.line,
            };
            self.observe("image coordinates", model, &si, &params, kind)?;
        }
        for (k, p) in data.points.iter().enumerate() {
            if let (PointKind::Gcp, Some(c), Some(s)) = (p.kind, p.coords_m, p.sigma_m) {
                self.observe(
                    "ground control",
                    Arc::new(PointObservation { observed_m: c }),
                    &s,
                    &[starts.points[k]],
                    ObservationKind::Gcp { point: k },
                )?;
            }
        }
        for (i, e) in data.eo_observations.iter().enumerate() {
            let Some(o) = e else { continue };
            let model = Arc::new(EoObservation::new(o.values, o.attitude));
            let kind = ObservationKind::Eo { image: i };
            if !o.attitude {
                self.observe(
                    "EO observations",
                    model,
                    &o.sigmas[..3],
                    &[starts.eo[i]],
                    kind,
                )?;
                continue;
            }
            // The angles' σ's as the covariance of the rotation residual about the camera
            // axes: M diag(σ²) Mᵀ (crate::model::attitude::attitude_sigmas).
            let m = attitude_sigmas(o.values[4], o.values[5]);
            let d = nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(
                o.sigmas[3].powi(2),
                o.sigmas[4].powi(2),
                o.sigmas[5].powi(2),
            ));
            let att = m * d * m.transpose();
            let mut cov = nalgebra::DMatrix::zeros(6, 6);
            for k in 0..3 {
                cov[(k, k)] = o.sigmas[k].powi(2);
                for l in 0..3 {
                    cov[(3 + k, 3 + l)] = att[(k, l)];
                }
            }
            self.problem.add_residual(
                "EO observations",
                self.obs.len() as u64,
                model,
                &Noise::Covariance(cov),
                &[starts.eo[i]],
            )?;
            self.obs.push(kind);
        }
        if data.measurements.is_empty() && data.eo_observations.iter().all(Option::is_none) {
            return Err(Error::Config(
                "the block has neither image measurements nor EO observations".into(),
            ));
        }
        Ok(())
    }

    /// The problem and the observation kinds.
    pub fn finish(self) -> (Problem, Vec<ObservationKind>) {
        (self.problem, self.obs)
    }
}

/// A prior's value and σ in the block's units, with its component names and unit.
struct Prior<'a> {
    value: &'a [f64],
    sigma: &'a [f64],
    components: &'static [&'static str],
    unit: &'static str,
}

const XYZ: &[&str] = &["x", "y", "z"];
const ENU: &[&str] = &["E", "N", "U"];

/// Priors on the estimated calibration parameters (`[priors]` of the project).
pub(super) fn add_priors(setup: &Setup, cal: &Calibration, obs: &mut Observer) -> Result<()> {
    let pr = &setup.project.priors;
    let estimated = |p: &Problem, id: ParamId| !p.block(id).fixed;
    if let Some(p) = &pr.dt_ms {
        for (k, &id) in cal.dts.iter().enumerate() {
            if estimated(&obs.problem, id) {
                let what = format!("time offset {}", cal.dt_names[k]);
                let (value, sigma) = ([p.value * 1e-3], [p.sigma * 1e-3]);
                let prior = Prior {
                    value: &value,
                    sigma: &sigma,
                    components: &["dt"],
                    unit: "s",
                };
                obs.prior(id, prior, what)?;
            }
        }
    }
    for c in 0..setup.project.cameras.len() {
        if let Some(p) = &pr.boresight_mdeg {
            if estimated(&obs.problem, cal.boresights[c]) {
                let v = p.value.map(|x| (x * 1e-3).to_radians());
                let s = p.sigma.map(|x| (x * 1e-3).to_radians());
                let prior = Prior {
                    value: &v,
                    sigma: &s,
                    components: &["omega", "phi", "kappa"],
                    unit: "rad",
                };
                obs.prior(cal.boresights[c], prior, setup.label("boresight", c))?;
            }
        }
        if let Some(p) = &pr.lever_arm_m {
            if estimated(&obs.problem, cal.levers[c]) {
                let prior = Prior {
                    value: &p.value,
                    sigma: &p.sigma,
                    components: XYZ,
                    unit: "m",
                };
                obs.prior(cal.levers[c], prior, setup.label("lever arm", c))?;
            }
        }
    }
    if let Some(p) = &pr.shift_m {
        for (k, &id) in cal.shifts.iter().enumerate() {
            let what = format!("GPS shift {}", cal.shift_names[k]);
            let prior = Prior {
                value: &p.value,
                sigma: &p.sigma,
                components: ENU,
                unit: "m",
            };
            obs.prior(id, prior, what)?;
        }
    }
    Ok(())
}
