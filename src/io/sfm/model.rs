//! The one model every AT/SfM reader fills (COLMAP, Bundler, OpenSfM, MicMac, Metashape, EO
//! tables): cameras with their lens models, images with their poses, points and tracks,
//! named (surveyed) points, and what the file said of times and σ's.
//!
//! A camera's lens is a [`CameraModel`] with named parameters, in COLMAP's terms (pixels,
//! the principal point from the corner of the top-left pixel; distortion of the
//! normalised coordinates): what the file gives, converted to syncal's camera by the
//! import ([`super::import::camera_section`]).

use std::collections::BTreeMap;

/// The camera models read. Focal lengths and principal points in pixels; k's radial and
/// p's tangential distortion of normalised image coordinates (COLMAP's definitions).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CameraModel {
    SimplePinhole {
        f: f64,
        cx: f64,
        cy: f64,
    },
    Pinhole {
        fx: f64,
        fy: f64,
        cx: f64,
        cy: f64,
    },
    SimpleRadial {
        f: f64,
        cx: f64,
        cy: f64,
        k: f64,
    },
    Radial {
        f: f64,
        cx: f64,
        cy: f64,
        k1: f64,
        k2: f64,
    },
    OpenCv {
        fx: f64,
        fy: f64,
        cx: f64,
        cy: f64,
        k1: f64,
        k2: f64,
        p1: f64,
        p2: f64,
    },
}

/// A camera model's kind, as COLMAP names and numbers it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModelKind {
    SimplePinhole,
    Pinhole,
    SimpleRadial,
    Radial,
    OpenCv,
}

impl ModelKind {
    /// Every kind read: COLMAP's name, model id and parameter count.
    pub const ALL: [(ModelKind, &'static str, i32, usize); 5] = [
        (ModelKind::SimplePinhole, "SIMPLE_PINHOLE", 0, 3),
        (ModelKind::Pinhole, "PINHOLE", 1, 4),
        (ModelKind::SimpleRadial, "SIMPLE_RADIAL", 2, 4),
        (ModelKind::Radial, "RADIAL", 3, 5),
        (ModelKind::OpenCv, "OPENCV", 4, 8),
    ];

    fn entry(self) -> (ModelKind, &'static str, i32, usize) {
        Self::ALL
            .into_iter()
            .find(|e| e.0 == self)
            .unwrap_or(Self::ALL[0])
    }

    pub fn of_name(name: &str) -> Option<ModelKind> {
        Self::ALL.iter().find(|e| e.1 == name).map(|e| e.0)
    }

    pub fn of_id(id: i32) -> Option<ModelKind> {
        Self::ALL.iter().find(|e| e.2 == id).map(|e| e.0)
    }

    pub fn name(self) -> &'static str {
        self.entry().1
    }

    pub fn parameter_count(self) -> usize {
        self.entry().3
    }

    /// The model of this kind with COLMAP's parameter list (None if it is too short).
    pub fn with_params(self, p: &[f64]) -> Option<CameraModel> {
        let p = p.get(..self.parameter_count())?;
        Some(match self {
            ModelKind::SimplePinhole => CameraModel::SimplePinhole {
                f: p[0],
                cx: p[1],
                cy: p[2],
            },
            ModelKind::Pinhole => CameraModel::Pinhole {
                fx: p[0],
                fy: p[1],
                cx: p[2],
                cy: p[3],
            },
            ModelKind::SimpleRadial => CameraModel::SimpleRadial {
                f: p[0],
                cx: p[1],
                cy: p[2],
                k: p[3],
            },
            ModelKind::Radial => CameraModel::Radial {
                f: p[0],
                cx: p[1],
                cy: p[2],
                k1: p[3],
                k2: p[4],
            },
            ModelKind::OpenCv => CameraModel::OpenCv {
                fx: p[0],
                fy: p[1],
                cx: p[2],
                cy: p[3],
                k1: p[4],
                k2: p[5],
                p1: p[6],
                p2: p[7],
            },
        })
    }

    /// Why a camera model is not read, with those that are.
    pub fn unknown(what: &str) -> String {
        format!(
            "camera model {what} is not read (read: {}); undistort the images or convert the camera",
            Self::ALL.map(|e| e.1).join(", ")
        )
    }
}

impl CameraModel {
    pub fn kind(&self) -> ModelKind {
        match self {
            CameraModel::SimplePinhole { .. } => ModelKind::SimplePinhole,
            CameraModel::Pinhole { .. } => ModelKind::Pinhole,
            CameraModel::SimpleRadial { .. } => ModelKind::SimpleRadial,
            CameraModel::Radial { .. } => ModelKind::Radial,
            CameraModel::OpenCv { .. } => ModelKind::OpenCv,
        }
    }

    /// COLMAP's parameter list.
    pub fn params(&self) -> Vec<f64> {
        match *self {
            CameraModel::SimplePinhole { f, cx, cy } => vec![f, cx, cy],
            CameraModel::Pinhole { fx, fy, cx, cy } => vec![fx, fy, cx, cy],
            CameraModel::SimpleRadial { f, cx, cy, k } => vec![f, cx, cy, k],
            CameraModel::Radial { f, cx, cy, k1, k2 } => vec![f, cx, cy, k1, k2],
            CameraModel::OpenCv {
                fx,
                fy,
                cx,
                cy,
                k1,
                k2,
                p1,
                p2,
            } => vec![fx, fy, cx, cy, k1, k2, p1, p2],
        }
    }

    /// Focal lengths in x and y (px).
    pub fn focal_px(&self) -> (f64, f64) {
        match *self {
            CameraModel::SimplePinhole { f, .. }
            | CameraModel::SimpleRadial { f, .. }
            | CameraModel::Radial { f, .. } => (f, f),
            CameraModel::Pinhole { fx, fy, .. } | CameraModel::OpenCv { fx, fy, .. } => (fx, fy),
        }
    }

    /// The principal point (px, from the corner of the top-left pixel).
    pub fn principal_point_px(&self) -> (f64, f64) {
        match *self {
            CameraModel::SimplePinhole { cx, cy, .. }
            | CameraModel::Pinhole { cx, cy, .. }
            | CameraModel::SimpleRadial { cx, cy, .. }
            | CameraModel::Radial { cx, cy, .. }
            | CameraModel::OpenCv { cx, cy, .. } => (cx, cy),
        }
    }

    /// Radial (k1, k2) and tangential (p1, p2) distortion, zero where the model has none.
    pub fn distortion(&self) -> [f64; 4] {
        match *self {
            CameraModel::SimplePinhole { .. } | CameraModel::Pinhole { .. } => [0.0; 4],
            CameraModel::SimpleRadial { k, .. } => [k, 0.0, 0.0, 0.0],
            CameraModel::Radial { k1, k2, .. } => [k1, k2, 0.0, 0.0],
            CameraModel::OpenCv { k1, k2, p1, p2, .. } => [k1, k2, p1, p2],
        }
    }
}

/// A camera of a model: its id, lens model and image size (px).
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    pub id: i64,
    pub model: CameraModel,
    pub width: u64,
    pub height: u64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub id: i64,
    pub camera_id: i64,
    pub name: String,
    /// qw, qx, qy, qz of R_cam_from_world; t.
    pub q_wxyz: [f64; 4],
    pub t: [f64; 3],
    /// (x, y, point3D id) of the triangulated observations.
    pub points: Vec<(f64, f64, i64)>,
}

/// Where a named point was surveyed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Surveyed {
    /// WGS84 latitude, longitude (deg) and height (m, of the file's height kind): OpenSfM.
    Wgs84([f64; 3]),
    /// Coordinates in the model's world (MicMac's GCP files), placed by the model frame.
    World([f64; 3]),
    /// Coordinates in the CRS of `--crs` (Metashape markers: the chunk's CRS).
    Crs([f64; 3]),
}

/// A named point of a model (ground control, or a named tie point): its survey when it has
/// one, with the σ's the file gives (m), and its measurements (image name, corner-origin
/// pixels).
#[derive(Clone, Debug, PartialEq)]
pub struct NamedPoint {
    pub id: String,
    pub surveyed: Option<Surveyed>,
    pub sigma_m: Option<[f64; 3]>,
    pub observations: Vec<(String, f64, f64)>,
}

/// A sparse model.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Model {
    pub cameras: BTreeMap<i64, Camera>,
    pub images: Vec<Image>,
    /// Point id → world coordinates.
    pub points: BTreeMap<i64, [f64; 3]>,
    /// What it is: "COLMAP text", "COLMAP binary", "Bundler v0.3".
    pub form: &'static str,
    /// What the reader converted or approximated.
    pub notes: Vec<String>,
    /// Named points with their measurements (surveyed: ground control; else tie points).
    pub named_points: Vec<NamedPoint>,
    /// Whether the images' poses were read (COLMAP) or are placeholders (Bundler, OpenSfM).
    pub has_poses: bool,
    /// Per image id: its time from the file (s: GPS seconds, or seconds of the GPS week).
    pub times: BTreeMap<i64, f64>,
    /// Image ids whose pose is a centre only (the file has no attitude for them).
    pub centres_only: std::collections::BTreeSet<i64>,
    /// Per image id: σ of its EO from the file (x, y, z m; ω, φ, κ mdeg).
    pub eo_sigmas: BTreeMap<i64, [f64; 6]>,
    /// Per camera id: the physical pixel size (mm) where the file gives it (Metashape).
    pub pixel_mm: BTreeMap<i64, f64>,
    /// Per image id: where the file gives it (file and line), where the reader knows.
    pub image_at: BTreeMap<i64, crate::error::Location>,
}
