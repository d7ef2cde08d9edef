//! `syncal points`: ground control and check points delivered in a CRS (UTM, a national
//! grid, geographic) with ellipsoidal or orthometric heights → `points.csv` (and, from an
//! OpenDroneMap gcp_list, `image_points.csv`) in the project's mapping frame.

use clap::{Args, ValueEnum};
use std::path::PathBuf;
use syncal::block::tables::PointKind;
use syncal::error::{Error, Result};
use syncal::frames::crs::{Crs, Geoid, Heights};
use syncal::frames::MappingFrame;
use syncal::io::project::ground_points::{read, GroundFrame};
use syncal::io::project::tables::{write_image_points, write_points};

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum HeightArg {
    Ellipsoidal,
    Orthometric,
}

/// Ground control and check point files and how to read them (shared with `import`).
#[derive(Args, Debug)]
pub struct GroundArgs {
    /// Ground control points: a CSV (point_id, x, y, z, sigma_x, sigma_y, sigma_z) or an
    /// OpenDroneMap gcp_list.txt.
    #[arg(long, value_name = "FILE")]
    pub gcps: Option<PathBuf>,
    /// Check points, in the same formats (their σ's are optional).
    #[arg(long, value_name = "FILE")]
    pub checkpoints: Option<PathBuf>,
    /// CRS of the coordinates where the file does not say: EPSG:NNNN, 'WGS84 UTM 32N', or a
    /// proj string.
    #[arg(long, value_name = "CRS")]
    pub crs: Option<String>,
    /// Kind of the files' heights.
    #[arg(long, value_enum, default_value = "ellipsoidal")]
    pub heights: HeightArg,
    /// Orthometric heights: a constant geoid undulation N (m), h = H + N.
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub undulation_m: Option<f64>,
    /// Orthometric heights: a geoid grid (.gtx or ISG) giving N.
    #[arg(long, value_name = "FILE")]
    pub geoid: Option<PathBuf>,
    /// σ of x, y, z (m) for files without σ columns.
    #[arg(long, value_name = "SX,SY,SZ")]
    pub sigma_m: Option<String>,
}

/// The parts of a [`GroundFrame`] the flags give.
pub struct Ground {
    pub crs: Option<Crs>,
    pub heights: Heights,
    pub default_sigma_m: Option<[f64; 3]>,
    pub files: Vec<(PathBuf, PointKind)>,
}

impl GroundArgs {
    pub fn parse(&self) -> Result<Ground> {
        let mut files = Vec::new();
        for (f, k) in [
            (&self.gcps, PointKind::Gcp),
            (&self.checkpoints, PointKind::Check),
        ] {
            if let Some(f) = f {
                files.push((f.clone(), k));
            }
        }
        Ok(Ground {
            crs: self
                .crs
                .as_deref()
                .map(Crs::parse)
                .transpose()
                .map_err(Error::Config)?,
            heights: heights_of(self.heights, self.undulation_m, self.geoid.as_deref())?,
            default_sigma_m: sigmas(self.sigma_m.as_deref())?,
            files,
        })
    }
}

impl Ground {
    /// The frame to read the files in.
    pub fn frame<'a>(&'a self, map: &'a MappingFrame) -> GroundFrame<'a> {
        GroundFrame {
            crs: self.crs.as_ref(),
            heights: &self.heights,
            map,
            default_sigma_m: self.default_sigma_m,
        }
    }
}

#[derive(Args, Debug)]
pub struct PointsArgs {
    #[command(flatten)]
    pub ground: GroundArgs,
    /// The project whose mapping frame receives the points ([block] origin).
    #[arg(long, value_name = "FILE", conflicts_with = "origin")]
    pub project: Option<PathBuf>,
    /// Or the mapping-frame origin lat_deg,lon_deg,h_m.
    #[arg(long, value_name = "LAT,LON,H", allow_hyphen_values = true)]
    pub origin: Option<String>,
    /// Output points table.
    #[arg(short, long, value_name = "FILE")]
    pub output: PathBuf,
    /// Output image measurements (from an ODM gcp_list).
    #[arg(long, value_name = "FILE")]
    pub image_points: Option<PathBuf>,
}

/// The kind of heights from the flags.
pub fn heights_of(
    kind: HeightArg,
    undulation_m: Option<f64>,
    geoid: Option<&std::path::Path>,
) -> Result<Heights> {
    match (kind, undulation_m, geoid) {
        (HeightArg::Ellipsoidal, None, None) => Ok(Heights::Ellipsoidal),
        (HeightArg::Ellipsoidal, _, _) => Err(Error::Config(
            "--undulation-m/--geoid are for --heights orthometric".into(),
        )),
        (HeightArg::Orthometric, Some(n), None) => Ok(Heights::Orthometric(Geoid::Constant(n))),
        (HeightArg::Orthometric, None, Some(p)) => Ok(Heights::Orthometric(Geoid::Grid(
            syncal::io::project::geoid::read(p)?,
        ))),
        (HeightArg::Orthometric, _, _) => Err(Error::Config(
            "--heights orthometric needs one of --undulation-m N or --geoid FILE".into(),
        )),
    }
}

/// `--sigma-m SX,SY,SZ`.
pub fn sigmas(text: Option<&str>) -> Result<Option<[f64; 3]>> {
    let Some(t) = text else { return Ok(None) };
    let v: Vec<f64> = t.split(',').filter_map(|x| x.trim().parse().ok()).collect();
    match v.as_slice() {
        [x, y, z] if v.iter().all(|s| *s > 0.0) => Ok(Some([*x, *y, *z])),
        _ => Err(Error::Config(format!(
            "--sigma-m '{t}' is not SX,SY,SZ (m, positive)"
        ))),
    }
}

fn origin(a: &PointsArgs) -> Result<syncal::frames::Geodetic> {
    if let Some(p) = &a.project {
        let b = syncal::block::project::Project::load(p)?.block;
        return Ok(syncal::frames::Geodetic::from_deg(
            b.origin_lat_deg,
            b.origin_lon_deg,
            b.origin_h_m,
        ));
    }
    let o = a.origin.as_deref().ok_or_else(|| {
        Error::Config("give the mapping frame: --project project.toml or --origin LAT,LON,H".into())
    })?;
    super::ingest::parse_origin(o)
}

pub fn run(a: PointsArgs) -> Result<()> {
    let ground = a.ground.parse()?;
    let map = MappingFrame::new(origin(&a)?);
    let frame = ground.frame(&map);
    let mut points = Vec::new();
    let mut image_points = Vec::new();
    let mut said = Vec::new();
    for (file, kind) in &ground.files {
        let kind = *kind;
        let g = read(file, kind, &frame)?;
        said.push(format!(
            "{} {} points from {} ({})",
            g.points.len(),
            kind.as_str(),
            file.display(),
            g.crs
        ));
        if let Some(p) = g.points.iter().find(|p| {
            points
                .iter()
                .any(|q: &syncal::block::tables::PointRow| q.point_id == p.point_id)
        }) {
            return Err(Error::Config(format!(
                "point '{}' is both a GCP and a check point",
                p.point_id
            )));
        }
        points.extend(g.points);
        image_points.extend(g.image_points);
    }
    if points.is_empty() {
        return Err(Error::Config(
            "give --gcps FILE and/or --checkpoints FILE".into(),
        ));
    }
    if !image_points.is_empty() && a.image_points.is_none() {
        return Err(Error::Config(format!(
            "the files carry {} image measurements: give --image-points FILE to keep them",
            image_points.len()
        )));
    }
    write_points(&a.output, &points)?;
    if let Some(p) = &a.image_points {
        write_image_points(p, &image_points)?;
    }
    for s in said {
        sayln!("{s}");
    }
    sayln!(
        "wrote {} ({} points in the mapping frame)",
        a.output.display(),
        points.len()
    );
    Ok(())
}
