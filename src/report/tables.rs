//! The per-image, per-point and per-observation results as CSV: `eo.csv` (adjusted
//! exterior orientations with σ's), `points.csv` (adjusted points with σ's and the
//! check-point differences, adjusted − known, with their predicted σ's) and
//! `residuals.csv` (every scalar observation: component name, residual and its unit,
//! redundancy number, standardized residual, rejected or not).

use crate::block::Outcome;
use crate::error::Result;
use crate::io::atomic::write_atomic;
use std::path::Path;

/// Writes `eo.csv`.
pub fn write_eo(path: &Path, o: &Outcome) -> Result<()> {
    write_atomic(path, |w| {
        writeln!(w, "image_id,x_m,y_m,z_m,omega_deg,phi_deg,kappa_deg,sigma_x_mm,sigma_y_mm,sigma_z_mm,sigma_omega_mdeg,sigma_phi_mdeg,sigma_kappa_mdeg")?;
        for i in &o.images {
            let (x, a, sx, sa) = (i.x_m, i.omega_phi_kappa_deg, i.sigma_x_mm, i.sigma_opk_mdeg);
            writeln!(
                w,
                "{},{:.4},{:.4},{:.4},{:.7},{:.7},{:.7},{:.1},{:.1},{:.1},{:.2},{:.2},{:.2}",
                i.image_id,
                x[0],
                x[1],
                x[2],
                a[0],
                a[1],
                a[2],
                sx[0],
                sx[1],
                sx[2],
                sa[0],
                sa[1],
                sa[2]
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
