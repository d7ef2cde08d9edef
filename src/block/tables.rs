//! The rows of a block's tables (docs/PROJECT.md): images, image measurements, points and
//! EO observations, as read at the border ([`crate::io::project::tables`]).

/// Kind of a point of `points.csv`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PointKind {
    /// Ground control point: coordinates and σ's, observed.
    Gcp,
    /// Check point: coordinates known, not used by the adjustment, compared after it.
    Check,
    /// Tie point: coordinates unknown.
    Tie,
}

impl PointKind {
    pub fn as_str(self) -> &'static str {
        match self {
            PointKind::Gcp => "gcp",
            PointKind::Check => "check",
            PointKind::Tie => "tie",
        }
    }

    pub fn parse(text: &str) -> Option<PointKind> {
        match text {
            "gcp" => Some(PointKind::Gcp),
            "check" => Some(PointKind::Check),
            "tie" => Some(PointKind::Tie),
            _ => None,
        }
    }
}

/// A row of `images.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageRow {
    pub image_id: String,
    pub camera_id: String,
    pub strip_id: String,
    /// The recorded time tag as written (GPS seconds); informative, the exposure table's
    /// epoch is the one used.
    pub t_recorded_gps_s: String,
    /// 1-based line in the file (0 for rows not read from a file).
    pub line: usize,
}

/// Image coordinates of a measurement, as the file gives them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ImageCoordinates {
    /// Camera frame, mm (x right, y up).
    Mm { x: f64, y: f64 },
    /// Pixels: column right, row down, origin at the corner of the top-left pixel.
    Px { col: f64, row: f64 },
}

/// A row of `image_points.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct ImagePointRow {
    pub image_id: String,
    pub point_id: String,
    pub coordinates: ImageCoordinates,
    pub line: usize,
}

/// A row of `points.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct PointRow {
    pub point_id: String,
    pub kind: PointKind,
    /// E, N, U in the mapping frame (m); required for GCPs and check points.
    pub coords_m: Option<[f64; 3]>,
    /// σ of E, N, U (m); required for GCPs.
    pub sigma_m: Option<[f64; 3]>,
    pub line: usize,
}

/// A row of `eo_observations.csv`: an exterior orientation observed by an external
/// aerial triangulation.
#[derive(Clone, Debug, PartialEq)]
pub struct EoObservationRow {
    pub image_id: String,
    /// X, Y, Z (m), ω, φ, κ (deg).
    pub values: [f64; 6],
    /// σ of X, Y, Z (m), ω, φ, κ (mdeg).
    pub sigmas: [f64; 6],
    /// Whether ω, φ, κ are observed; a centre-only row (empty angle fields) has `false` and
    /// `values[3..]`, `sigmas[3..]` unused.
    pub attitude: bool,
    pub line: usize,
}
