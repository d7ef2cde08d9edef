//! `syncal points`: ground control and check points delivered in a CRS (UTM, a national
//! grid, geographic) with ellipsoidal or orthometric heights → `points.csv` (and, from an
//! OpenDroneMap gcp_list, `image_points.csv`) in the project's mapping frame.

use super::common::{parse_origin, GroundArgs};
use clap::Args;
use std::path::PathBuf;
use syncal::block::tables::PointRow;
use syncal::error::{Error, Location, Result};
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
    // The file each point came from, for naming a point given twice.
    let mut from: Vec<&std::path::Path> = Vec::new();
    // The files that carry image measurements.
    let mut image_files = Vec::new();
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
        for p in &g.points {
            if let Some((q, f)) = points
                .iter()
                .zip(&from)
                .find(|(q, _): &(&PointRow, _)| q.point_id == p.point_id)
            {
                let what = if p.kind == q.kind {
                    format!("is given twice as a {}", p.kind.as_str())
                } else {
                    "is both a GCP and a check point".to_string()
                };
                return Err(Error::input_at(
                    Location::line(file, p.line),
                    format!(
                        "point '{}' {what}: a {} here and a {} in {} line {} (one name, one point)",
                        p.point_id,
                        p.kind.as_str(),
                        q.kind.as_str(),
                        f.display(),
                        q.line
                    ),
                ));
            }
        }
        from.extend(std::iter::repeat_n(file.as_path(), g.points.len()));
        if !g.image_points.is_empty() {
            image_files.push(file.display().to_string());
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
            "{} image measurements in {} (an ODM gcp_list): give --image-points FILE to keep them",
            image_points.len(),
            image_files.join(", ")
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
