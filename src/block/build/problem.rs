//! The problem of a block as built: the engine's [`Problem`] with the meaning of its
//! parameter blocks and of each observation block ([`BlockProblem`], [`ObservationKind`]),
//! and what every phase of the build reads of the block and its settings ([`Setup`]).

use crate::adjust::{ParamId, Problem};
use crate::block::data::BlockData;
use crate::block::project::{CameraSection, ControlModel, Project};
use crate::error::{Error, Result};
use crate::frames::rotation::{map_from_nav_constant, map_from_nav_rigorous};
use crate::frames::{MapFromNavForm, OmegaPhiKappa};
use nalgebra::{Matrix3, Vector3};

/// A prior on a calibration parameter: its label, component names and unit.
#[derive(Clone, Debug, PartialEq)]
pub struct PriorKind {
    pub what: String,
    pub components: &'static [&'static str],
    pub unit: &'static str,
}

/// What an observation block is, for reports.
#[derive(Clone, Debug, PartialEq)]
pub enum ObservationKind {
    Image {
        image: usize,
        point: usize,
        /// The measurement's line in the image-points table: the residual rows keep the
        /// file's order, while the adjustment takes the measurements point by point.
        line: usize,
    },
    Gcp {
        point: usize,
    },
    Eo {
        image: usize,
    },
    /// A prior on a calibration parameter (boxed: an observation kind is kept for each of
    /// millions of observations, and this is the only large one).
    Prior(Box<PriorKind>),
    Position {
        image: usize,
    },
    /// Relative control between images `from` (t1) and `image` (t2).
    RelativePosition {
        from: usize,
        image: usize,
    },
    RelativeAttitude {
        from: usize,
        image: usize,
    },
    Attitude {
        image: usize,
    },
    Velocity {
        image: usize,
    },
}

impl ObservationKind {
    /// The name and unit of component `k` of this observation's residual (v = f(x̂) − l in
    /// the model's units: image coordinates in mm, positions in m, angles in rad).
    pub fn component(&self, k: usize) -> (&'static str, &'static str) {
        const ENU: [&str; 3] = ["E", "N", "U"];
        const HPR: [&str; 3] = ["heading", "pitch", "roll"];
        let pick = |names: &[&'static str], unit: &'static str| {
            (names.get(k).copied().unwrap_or("?"), unit)
        };
        match self {
            ObservationKind::Image { .. } => pick(&["x", "y"], "mm"),
            ObservationKind::Gcp { .. } | ObservationKind::Position { .. } => pick(&ENU, "m"),
            ObservationKind::RelativePosition { .. } => pick(&["dE", "dN", "dU"], "m"),
            ObservationKind::Velocity { .. } => pick(&ENU, "m/s"),
            ObservationKind::Attitude { .. } => pick(&HPR, "rad"),
            ObservationKind::RelativeAttitude { .. } => {
                pick(&["dheading", "dpitch", "droll"], "rad")
            }
            ObservationKind::Eo { .. } if k < 3 => pick(&["X", "Y", "Z"], "m"),
            // The attitude residual is a rotation about the camera axes (EoObservation).
            ObservationKind::Eo { .. } => (
                ["rotation_x", "rotation_y", "rotation_z"]
                    .get(k - 3)
                    .copied()
                    .unwrap_or("?"),
                "rad",
            ),
            ObservationKind::Prior(p) => pick(p.components, p.unit),
        }
    }
}

/// The calibration blocks of one camera (those estimated).
pub struct CameraBlocks {
    pub id: String,
    pub boresight: Option<ParamId>,
    pub lever_arm: Option<ParamId>,
    pub interior: Option<ParamId>,
    pub distortion: Option<ParamId>,
}

/// The built problem and the meaning of its blocks.
pub struct BlockProblem {
    pub problem: Problem,
    pub eo: Vec<ParamId>,
    pub points: Vec<ParamId>,
    pub shifts: Vec<ParamId>,
    /// Shift drift blocks (m/s), one per shift, when estimated.
    pub drifts: Vec<ParamId>,
    /// Strip names in shift order (one "block" entry for a block shift).
    pub shift_names: Vec<String>,
    /// Per camera, the estimated calibration blocks.
    pub cameras: Vec<CameraBlocks>,
    /// Every estimated Δt block with its name ("block" for one Δt).
    pub dts: Vec<(String, ParamId)>,
    /// Per observation block (problem order): what it is.
    pub obs: Vec<ObservationKind>,
}

/// What every phase needs to know about the block and the settings.
pub(crate) struct Setup<'a> {
    pub project: &'a Project,
    pub data: &'a BlockData,
    /// Camera index of each image.
    pub cam_of: Vec<usize>,
    /// Several cameras: block names carry the camera id.
    pub multi: bool,
    pub control: ControlModel,
    /// Relative control (eqs. 5–8).
    pub relative: bool,
    /// Spatio-temporal control (eqs. 3–4, 7–8).
    pub temporal: bool,
    /// Any aerial control at all.
    pub has_control: bool,
    /// The boresight is observable: some exposure has an attitude, and image measurements or
    /// EO angles observe the camera's attitude too.
    pub boresight_observable: bool,
    /// Starting boresight Υ0 (rad) and R_c^b(Υ0) per camera.
    pub boresight0_rad: Vec<[f64; 3]>,
    pub body_from_camera0: Vec<Matrix3<f64>>,
    /// A^c + N^c per camera (m, camera frame).
    pub lever_and_nodal_m: Vec<Vector3<f64>>,
}

impl<'a> Setup<'a> {
    pub(super) fn new(project: &'a Project, data: &'a BlockData) -> Result<Setup<'a>> {
        let cams = &project.cameras;
        if cams.is_empty() {
            return Err(Error::Config("no camera in the project".into()));
        }
        // The camera of each image (found when the tables were read).
        let cam_of = data.camera_of.clone();
        let control = project.adjustment.control;
        let relative = matches!(
            control,
            ControlModel::SpatialRelative | ControlModel::SpatioTemporalRelative
        );
        let temporal = matches!(
            control,
            ControlModel::SpatioTemporalAbsolute | ControlModel::SpatioTemporalRelative
        );
        let boresight0_rad: Vec<[f64; 3]> = cams
            .iter()
            .map(|c| c.boresight_deg.map(f64::to_radians))
            .collect();
        let body_from_camera0 = boresight0_rad
            .iter()
            .map(|b| OmegaPhiKappa::new(b[0], b[1], b[2]).matrix())
            .collect();
        let lever_and_nodal_m = cams
            .iter()
            .map(|c| {
                Vector3::new(
                    c.lever_arm_m[0],
                    c.lever_arm_m[1],
                    c.lever_arm_m[2] + c.nodal_m,
                )
            })
            .collect();
        Ok(Setup {
            project,
            data,
            cam_of,
            multi: cams.len() > 1,
            control,
            relative,
            temporal,
            has_control: control != ControlModel::None,
            boresight_observable: data.exposures.iter().any(|e| e.attitude.is_some())
                && (!data.measurements.is_empty()
                    || data.eo_observations.iter().flatten().any(|o| o.attitude)),
            boresight0_rad,
            body_from_camera0,
            lever_and_nodal_m,
        })
    }

    /// A block name, with the camera id when the block has several cameras.
    pub(super) fn label(&self, what: &str, c: usize) -> String {
        if self.multi {
            format!("{what} ({})", self.project.cameras[c].id)
        } else {
            what.to_string()
        }
    }

    /// The camera of image `i`.
    pub(super) fn camera(&self, i: usize) -> &'a CameraSection {
        &self.project.cameras[self.cam_of[i]]
    }

    /// R_l'^l at exposure `i` (rigorous, or the paper's constant form).
    pub(super) fn map_from_nav(&self, i: usize) -> Matrix3<f64> {
        match self.project.adjustment.map_from_nav {
            MapFromNavForm::Rigorous => {
                let o = self.data.frame.origin;
                let p = self.data.exposures[i].position;
                map_from_nav_rigorous(o.lat_rad, o.lon_rad, p.lat_rad, p.lon_rad)
            }
            MapFromNavForm::PaperConstant => map_from_nav_constant(),
        }
    }
}
