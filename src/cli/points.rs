//! `syncal points`: ground control and check points delivered in a CRS (UTM, a national
//! grid, geographic) with ellipsoidal or orthometric heights → `points.csv` (and, from an
//! OpenDroneMap gcp_list, `image_points.csv`) in the project's mapping frame.

use super::common::{parse_origin, GroundArgs};
use clap::Args;
use std::path::PathBuf;
use syncal::error::{Error, Result};
use syncal::frames::MappingFrame;
use syncal::io::project::ground_points::read;
use syncal::io::project::tables::{write_image_points, write_points};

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
    parse_origin(o)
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
