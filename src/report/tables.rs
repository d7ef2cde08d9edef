//! The per-image, per-point and per-observation results as CSV: `eo.csv` (adjusted
//! exterior orientations with σ's), `points.csv` (adjusted points with σ's and the
//! check-point differences, adjusted − known, with their predicted σ's) and
//! `residuals.csv` (every scalar observation: component name, residual and its unit,
//! redundancy number, standardized residual, rejected or not).

use crate::block::outcome::ImageResult;
use crate::block::Outcome;
use crate::error::{Error, Result};
use crate::frames::crs::{Crs, Geoid, Heights, Place};
use crate::frames::{Geodetic, MappingFrame, OmegaPhiKappa};
use crate::io::atomic::write_atomic;
use nalgebra::Vector3;
use std::path::Path;

/// Writes `eo.csv`.
pub fn write_eo(path: &Path, o: &Outcome) -> Result<()> {
    write_atomic(path, |w| {
        writeln!(w, "image_id,x_m,y_m,z_m,omega_deg,phi_deg,kappa_deg,sigma_x_mm,sigma_y_mm,sigma_z_mm,sigma_omega_mdeg,sigma_phi_mdeg,sigma_kappa_mdeg")?;
        for i in &o.images {
            let (x, sx) = (i.x_m, i.sigma_x_mm);
            let (a, sa) = angles(i, i.omega_phi_kappa_deg);
            writeln!(
                w,
                "{},{:.4},{:.4},{:.4},{a},{:.1},{:.1},{:.1},{sa}",
                i.image_id, x[0], x[1], x[2], sx[0], sx[1], sx[2]
            )?;
        }
        Ok(())
    })
}

/// The ω φ κ and σ fields of an image (empty when its angles are held).
pub fn angles(i: &ImageResult, a: [f64; 3]) -> (String, String) {
    if i.attitude_held {
        return (",,".into(), ",,".into());
    }
    let s = i.sigma_opk_mdeg;
    (
        format!("{:.7},{:.7},{:.7}", a[0], a[1], a[2]),
        format!("{:.2},{:.2},{:.2}", s[0], s[1], s[2]),
    )
}

/// The images (and points) of an outcome in its project CRS: positions (projected:
/// easting, northing; geographic: longitude, latitude in degrees; heights ellipsoidal or
/// orthometric) and ω φ κ about the CRS's axes at each centre (grid north; ENU for a
/// geographic CRS). None without `[block] crs`.
pub struct InCrs<'o> {
    pub name: String,
    pub geographic: bool,
    /// Image, position, ω φ κ (deg).
    pub images: Vec<(&'o ImageResult, [f64; 3], [f64; 3])>,
    pub points: Vec<(&'o crate::block::outcome::PointResult, [f64; 3])>,
}

impl InCrs<'_> {
    /// The header names of x and y, and their decimals.
    pub fn xy(&self) -> (&'static str, usize) {
        if self.geographic {
            ("lon_deg,lat_deg", 10)
        } else {
            ("easting_m,northing_m", 4)
        }
    }
}

/// The outcome in its CRS ([`InCrs`]).
pub fn in_crs(o: &Outcome) -> Result<Option<InCrs<'_>>> {
    let (Some(oc), Some(origin)) = (&o.output_crs, o.origin_deg_m) else {
        return Ok(None);
    };
    let crs = Crs::parse(&oc.name).map_err(Error::Config)?;
    let heights = match (oc.undulation_m, &oc.geoid) {
        (Some(n), _) => Heights::Orthometric(Geoid::Constant(n)),
        (None, Some(g)) => Heights::Orthometric(Geoid::Grid(crate::io::project::geoid::read(g)?)),
        (None, None) => Heights::Ellipsoidal,
    };
    let map = MappingFrame::new(Geodetic::from_deg(origin[0], origin[1], origin[2]));
    let place = Place {
        crs: &crs,
        heights: &heights,
        map: &map,
    };
    let fail = |what: &str, e: String| Error::Config(format!("{what} in {}: {e}", oc.name));
    let mut images = Vec::with_capacity(o.images.len());
    for i in &o.images {
        let c = place
            .from_map(&Vector3::from(i.x_m))
            .map_err(|e| fail(&i.image_id, e))?;
        let r = place.map_from_axes(c).map_err(|e| fail(&i.image_id, e))?;
        let a = i.omega_phi_kappa_deg.map(f64::to_radians);
        let g = OmegaPhiKappa::from_matrix(
            &(r.transpose() * OmegaPhiKappa::new(a[0], a[1], a[2]).matrix()),
        );
        images.push((
            i,
            c,
            [g.omega_rad, g.phi_rad, g.kappa_rad].map(f64::to_degrees),
        ));
    }
    let mut points = Vec::with_capacity(o.points.len());
    for p in &o.points {
        let c = place
            .from_map(&Vector3::from(p.coords_m))
            .map_err(|e| fail(&p.point_id, e))?;
        points.push((p, c));
    }
    Ok(Some(InCrs {
        name: oc.name.clone(),
        geographic: crs.is_geographic(),
        images,
        points,
    }))
}

/// Each image with its position and ω φ κ (deg): in the CRS when given, else in the
/// mapping frame.
pub fn image_rows<'o>(
    o: &'o Outcome,
    c: Option<&InCrs<'o>>,
) -> Vec<(&'o ImageResult, [f64; 3], [f64; 3])> {
    match c {
        Some(c) => c.images.clone(),
        None => o
            .images
            .iter()
            .map(|i| (i, i.x_m, i.omega_phi_kappa_deg))
            .collect(),
    }
}

/// Writes an EO table of the outcome: in its CRS (as `eo_crs.csv`) or, without one, in the
/// mapping frame; σ's in mm and mdeg. `syncal import eo-csv` reads it back.
pub fn write_eo_table(path: &Path, o: &Outcome, c: Option<&InCrs>) -> Result<()> {
    let rows = image_rows(o, c);
    let (xy, prec) = c.map_or(("x_m,y_m", 4), |c| c.xy());
    let z = if c.is_some() { "height_m" } else { "z_m" };
    write_atomic(path, |w| {
        writeln!(w, "image_id,{xy},{z},omega_deg,phi_deg,kappa_deg,sigma_x_mm,sigma_y_mm,sigma_z_mm,sigma_omega_mdeg,sigma_phi_mdeg,sigma_kappa_mdeg")?;
        for (i, c, opk) in &rows {
            let (a, sa) = angles(i, *opk);
            let s = i.sigma_x_mm;
            writeln!(
                w,
                "{},{:.prec$},{:.prec$},{:.4},{a},{:.1},{:.1},{:.1},{sa}",
                i.image_id, c[0], c[1], c[2], s[0], s[1], s[2]
            )?;
        }
        Ok(())
    })
}

/// The CRS outputs of `[block] crs`: `eo_crs.csv` and `points_crs.csv`, the rows of `eo.csv`
/// and `points.csv` in the CRS ([`InCrs`]). The σ's stay those of the mapping-frame axes
/// (the grid convergence between them is ignored; exact when σx = σy). Nothing is written
/// without a CRS.
pub fn write_crs_tables(dir: &Path, o: &Outcome) -> Result<()> {
    let Some(c) = in_crs(o)? else {
        return Ok(());
    };
    write_eo_table(&dir.join("eo_crs.csv"), o, Some(&c))?;
    let (xy, prec) = c.xy();
    write_atomic(&dir.join("points_crs.csv"), |w| {
        writeln!(
            w,
            "point_id,kind,{xy},height_m,sigma_e_mm,sigma_n_mm,sigma_u_mm"
        )?;
        for (p, c) in &c.points {
            let s = p.sigma_mm;
            writeln!(
                w,
                "{},{},{:.prec$},{:.prec$},{:.4},{:.1},{:.1},{:.1}",
                p.point_id,
                p.kind.as_str(),
                c[0],
                c[1],
                c[2],
                s[0],
                s[1],
                s[2]
            )?;
        }
        Ok(())
    })
}

/// Writes `points.csv`.
pub fn write_points(path: &Path, o: &Outcome) -> Result<()> {
    write_atomic(path, |w| {
        writeln!(w, "point_id,kind,e_m,n_m,u_m,sigma_e_mm,sigma_n_mm,sigma_u_mm,check_de_mm,check_dn_mm,check_du_mm,check_sigma_e_mm,check_sigma_n_mm,check_sigma_u_mm")?;
        let three = |v: Option<[f64; 3]>| {
            v.map_or(",,".to_string(), |d| {
                format!("{:.1},{:.1},{:.1}", d[0], d[1], d[2])
            })
        };
        for p in &o.points {
            let d = format!("{},{}", three(p.check_diff_mm), three(p.check_sigma_mm));
            let (c, s) = (p.coords_m, p.sigma_mm);
            writeln!(
                w,
                "{},{},{:.4},{:.4},{:.4},{:.1},{:.1},{:.1},{}",
                p.point_id,
                p.kind.as_str(),
                c[0],
                c[1],
                c[2],
                s[0],
                s[1],
                s[2],
                d
            )?;
        }
        Ok(())
    })
}

/// Writes `residuals.csv` (an empty field where a value does not exist).
pub fn write_residuals(path: &Path, o: &Outcome) -> Result<()> {
    write_atomic(path, |w| {
        writeln!(
            w,
            "group,observation,component,residual,unit,redundancy_number,standardized_residual,rejected"
        )?;
        for r in &o.residuals {
            let v = r.residual.map_or(String::new(), |v| format!("{v:.6e}"));
            let ws = r.standardized.map_or(String::new(), |v| format!("{v:.3}"));
            writeln!(
                w,
                "{},{},{},{v},{},{:.4},{ws},{}",
                r.group, r.observation, r.component_name, r.unit, r.redundancy, r.rejected
            )?;
        }
        Ok(())
    })
}
