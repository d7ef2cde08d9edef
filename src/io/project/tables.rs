//! The block tables of a project — `images.csv`, `image_points.csv`, `points.csv` and
//! `eo_observations.csv` — read and written through one set of row types
//! ([`crate::block::tables`]), by the adjustment and by the simulator alike
//! (docs/FORMATS.md §3.2).
//!
//! The readers check each row on its own (values present, numbers finite, σ's positive,
//! kinds known) and name the file, line and column of anything wrong; the cross-checks
//! between tables (ids that exist, cameras of the project) are
//! [`crate::io::project::block`]'s. Columns are found by name, in any order; the delimiter is
//! detected from the header; `#` lines are comments.

use crate::block::tables::{
    EoObservationRow, ImageCoordinates, ImagePointRow, ImageRow, PointKind, PointRow,
};
use crate::error::{Error, Location, Result};
use crate::io::atomic::write_atomic;
use crate::io::text::{chunk_lines, data_lines, line_chunks, split_fields, split_into, Delimiter};
use rayon::prelude::*;
use std::io::Write;
use std::path::Path;

/// Column names of `eo_observations.csv`, values then σ's.
pub const EO_COLUMNS: [&str; 12] = [
    "x_m",
    "y_m",
    "z_m",
    "omega_deg",
    "phi_deg",
    "kappa_deg",
    "sigma_x_m",
    "sigma_y_m",
    "sigma_z_m",
    "sigma_omega_mdeg",
    "sigma_phi_mdeg",
    "sigma_kappa_mdeg",
];

/// A delimited table: the header, and the data lines in chunks (with the number of each
/// chunk's first line) to be parsed in parallel.
pub(crate) struct Table<'a> {
    path: &'a Path,
    header: Vec<String>,
    pub header_line: usize,
    delimiter: Delimiter,
    chunks: Vec<(usize, &'a str)>,
}

impl<'a> Table<'a> {
    pub fn parse(path: &'a Path, text: &'a str) -> Result<Table<'a>> {
        // The header: the first line that is neither blank nor a comment; the data lines
        // start after its line end.
        let (hl, h) = data_lines(text, Some("#"))
            .next()
            .ok_or_else(|| Error::input_at(Location::file(path), "empty file: no header"))?;
        let h_end = h.as_ptr() as usize - text.as_ptr() as usize + h.len();
        let offset = text[h_end..]
            .find('\n')
            .map_or(text.len(), |k| h_end + k + 1);
        let d = Delimiter::detect(h);
        let header: Vec<String> = split_fields(h, d).iter().map(|s| s.to_string()).collect();
        Ok(Table {
            path,
            header,
            header_line: hl,
            delimiter: d,
            chunks: line_chunks(&text[offset..], hl + 1),
        })
    }

    /// Each data row made by `make(line, fields)` — in parallel by chunks, in file order;
    /// the first bad row in file order is the error.
    pub fn map_rows<T: Send>(
        &self,
        make: impl Fn(usize, &[&'a str]) -> Result<T> + Sync,
    ) -> Result<Vec<T>> {
        self.map_rows_with(|| (), |_, line, row| make(line, row))
    }

    /// [`Table::map_rows`] with a state made by `init` for each chunk and passed to every
    /// row of it (a cache of the last ids looked up, say).
    pub fn map_rows_with<S, T: Send>(
        &self,
        init: impl Fn() -> S + Sync,
        make: impl Fn(&mut S, usize, &[&'a str]) -> Result<T> + Sync,
    ) -> Result<Vec<T>> {
        let parts: Vec<Result<Vec<T>>> = self
            .chunks
            .par_iter()
            .map(|&(first, chunk)| {
                let mut state = init();
                let mut fields = Vec::new();
                let mut out = Vec::new();
                for (n, l) in chunk_lines(first, chunk, Some("#")) {
                    fields.clear();
                    split_into(l, self.delimiter, &mut fields);
                    out.push(make(&mut state, n, &fields)?);
                }
                Ok(out)
            })
            .collect();
        let total = parts.iter().map(|p| p.as_ref().map_or(0, Vec::len)).sum();
        let mut rows = Vec::with_capacity(total);
        for part in parts {
            rows.extend(part?);
        }
        Ok(rows)
    }

    pub fn col(&self, name: &str) -> Result<usize> {
        self.opt_col(name).ok_or_else(|| {
            Error::input(
                Location::line(self.path, self.header_line),
                name,
                format!("column missing (columns: {})", self.header.join(", ")),
            )
        })
    }

    pub fn opt_col(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    fn at(&self, line: usize) -> Location {
        Location::line(self.path, line)
    }

    /// Whether a row has a non-empty value in column `c`.
    pub fn has(row: &[&str], c: usize) -> bool {
        row.get(c).is_some_and(|s| !s.is_empty())
    }

    pub fn get(&self, row: &[&'a str], line: usize, c: usize) -> Result<&'a str> {
        row.get(c)
            .copied()
            .filter(|s| !s.is_empty())
            .ok_or_else(|| Error::input(self.at(line), self.header[c].as_str(), "missing value"))
    }

    /// A finite number.
    pub fn num(&self, row: &[&'a str], line: usize, c: usize) -> Result<f64> {
        let s = self.get(row, line, c)?;
        let v: f64 = s.parse().map_err(|_| {
            Error::input(
                self.at(line),
                self.header[c].as_str(),
                format!("'{s}' is not a number"),
            )
        })?;
        if !v.is_finite() {
            return Err(Error::input(
                self.at(line),
                self.header[c].as_str(),
                "not finite",
            ));
        }
        Ok(v)
    }

    /// A finite, positive number (a σ).
    pub fn sigma(&self, row: &[&'a str], line: usize, c: usize) -> Result<f64> {
        let v = self.num(row, line, c)?;
        if v <= 0.0 {
            return Err(Error::input(
                self.at(line),
                self.header[c].as_str(),
                "sigmas must be positive",
            ));
        }
        Ok(v)
    }

    /// Three finite numbers.
    pub fn num3(&self, row: &[&'a str], line: usize, c: [usize; 3]) -> Result<[f64; 3]> {
        Ok([
            self.num(row, line, c[0])?,
            self.num(row, line, c[1])?,
            self.num(row, line, c[2])?,
        ])
    }
}

/// Maps a table's text (UTF-8 checked; no copy of the file in the heap).
pub(crate) fn read_text(path: &Path) -> Result<crate::io::text::MappedText> {
    crate::io::text::MappedText::open(path)
}

/// Reads `images.csv`.
pub fn read_images(path: &Path) -> Result<Vec<ImageRow>> {
    let text = read_text(path)?;
    parse_images(path, text.as_str())
}

/// Parses the text of `images.csv` (named `path` in messages).
pub fn parse_images(path: &Path, text: &str) -> Result<Vec<ImageRow>> {
    let t = Table::parse(path, text)?;
    let (ci, cc, cs) = (t.col("image_id")?, t.col("camera_id")?, t.col("strip_id")?);
    let ct = t.col("t_recorded_gps_s")?;
    t.map_rows(|line, row| {
        Ok(ImageRow {
            image_id: t.get(row, line, ci)?.to_string(),
            camera_id: t.get(row, line, cc)?.to_string(),
            strip_id: t.get(row, line, cs)?.to_string(),
            t_recorded_gps_s: row.get(ct).copied().unwrap_or("").to_string(),
            line,
        })
    })
}

/// Reads `points.csv`: kinds known, GCPs and check points with coordinates, GCPs with
/// positive σ's.
pub fn read_points(path: &Path) -> Result<Vec<PointRow>> {
    let text = read_text(path)?;
    parse_points(path, text.as_str())
}

/// Parses the text of `points.csv` (named `path` in messages).
pub fn parse_points(path: &Path, text: &str) -> Result<Vec<PointRow>> {
    let t = Table::parse(path, text)?;
    let (cp, ck) = (t.col("point_id")?, t.col("kind")?);
    let coords = [t.col("e_m")?, t.col("n_m")?, t.col("u_m")?];
    let sig = ["sigma_e_m", "sigma_n_m", "sigma_u_m"].map(|c| t.opt_col(c));
    t.map_rows(|line, row| {
        let id = t.get(row, line, cp)?.to_string();
        let kind_text = t.get(row, line, ck)?;
        let kind = PointKind::parse(kind_text).ok_or_else(|| {
            Error::input(
                Location::line(path, line),
                "kind",
                format!("'{kind_text}' is not gcp, check or tie"),
            )
        })?;
        let coords_m = if coords.iter().all(|&c| Table::has(row, c)) {
            Some(t.num3(row, line, coords)?)
        } else {
            None
        };
        if kind != PointKind::Tie && coords_m.is_none() {
            let what = if kind == PointKind::Gcp {
                "control"
            } else {
                "check"
            };
            return Err(Error::input(
                Location::line(path, line),
                "e_m",
                format!("{what} point '{id}' needs coordinates"),
            ));
        }
        let sigma_m = match sig {
            [Some(a), Some(b), Some(c)] if [a, b, c].iter().all(|&c| Table::has(row, c)) => Some([
                t.sigma(row, line, a)?,
                t.sigma(row, line, b)?,
                t.sigma(row, line, c)?,
            ]),
            _ => None,
        };
        if kind == PointKind::Gcp && sigma_m.is_none() {
            return Err(Error::input(
                Location::line(path, line),
                "sigma_e_m",
                format!("control point '{id}' needs sigma_e_m, sigma_n_m, sigma_u_m"),
            ));
        }
        Ok(PointRow {
            point_id: id,
            kind,
            coords_m,
            sigma_m,
            line,
        })
    })
}

/// Reads `image_points.csv`: mm (`x_mm`, `y_mm`) or pixel (`col_px`, `row_px`) columns.
pub fn read_image_points(path: &Path) -> Result<Vec<ImagePointRow>> {
    let text = read_text(path)?;
    parse_image_points(path, text.as_str())
}

/// Parses the text of `image_points.csv` (named `path` in messages).
pub fn parse_image_points(path: &Path, text: &str) -> Result<Vec<ImagePointRow>> {
    image_point_rows(
        path,
        text,
        || (),
        |_, image_id, point_id, coordinates, line| {
            Ok(ImagePointRow {
                image_id: image_id.to_string(),
                point_id: point_id.to_string(),
                coordinates,
                line,
            })
        },
    )
}

/// A row of `image_points.csv` with its image and point ids resolved to indices.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResolvedImagePoint {
    pub image: usize,
    pub point: usize,
    pub coordinates: ImageCoordinates,
    pub line: usize,
}

/// The last id looked up and what it gave: consecutive rows of a table mostly repeat an
/// image id or a point id (files are written image by image or point by point).
struct LastId<'a>(Option<(&'a str, usize)>);

impl<'a> LastId<'a> {
    fn get(&mut self, id: &'a str, find: impl Fn(&str) -> Option<usize>) -> Option<usize> {
        match self.0 {
            Some((last, k)) if last == id => Some(k),
            _ => {
                let k = find(id)?;
                self.0 = Some((id, k));
                Some(k)
            }
        }
    }
}

/// Reads `image_points.csv`, resolving each row's ids by `image_of` and `point_of` as it
/// goes (no id strings kept for millions of rows); an id they do not know is an error
/// naming the line, the column and the id.
pub fn read_image_points_resolved(
    path: &Path,
    image_of: &(dyn Fn(&str) -> Option<usize> + Sync),
    point_of: &(dyn Fn(&str) -> Option<usize> + Sync),
) -> Result<Vec<ResolvedImagePoint>> {
    let text = read_text(path)?;
    image_point_rows(
        path,
        text.as_str(),
        || (LastId(None), LastId(None)),
        |(last_image, last_point), image_id, point_id, coordinates, line| {
            let unknown = |field: &str, what: &str, id: &str| {
                Error::input(
                    Location::line(path, line),
                    field,
                    format!("unknown {what} '{id}'"),
                )
            };
            Ok(ResolvedImagePoint {
                image: last_image
                    .get(image_id, image_of)
                    .ok_or_else(|| unknown("image_id", "image", image_id))?,
                point: last_point
                    .get(point_id, point_of)
                    .ok_or_else(|| unknown("point_id", "point", point_id))?,
                coordinates,
                line,
            })
        },
    )
}

/// The rows of `image_points.csv`, each made by `make(state, image_id, point_id,
/// coordinates, line)` — in parallel, with a state made by `init` for each chunk of rows;
/// the first bad line (in file order) is the error.
fn image_point_rows<'a, S, T: Send>(
    path: &'a Path,
    text: &'a str,
    init: impl Fn() -> S + Sync,
    make: impl Fn(&mut S, &'a str, &'a str, ImageCoordinates, usize) -> Result<T> + Sync,
) -> Result<Vec<T>> {
    let t = Table::parse(path, text)?;
    let (ci, cp) = (t.col("image_id")?, t.col("point_id")?);
    let mm = t.opt_col("x_mm").zip(t.opt_col("y_mm"));
    let px = t.opt_col("col_px").zip(t.opt_col("row_px"));
    if mm.is_none() && px.is_none() {
        return Err(Error::input(
            Location::line(path, t.header_line),
            "x_mm",
            "columns x_mm, y_mm (or col_px, row_px) missing",
        ));
    }
    t.map_rows_with(init, |state, line, row| {
        let coordinates = match (mm, px) {
            (Some((a, b)), _) => ImageCoordinates::Mm {
                x: t.num(row, line, a)?,
                y: t.num(row, line, b)?,
            },
            (None, Some((a, b))) => ImageCoordinates::Px {
                col: t.num(row, line, a)?,
                row: t.num(row, line, b)?,
            },
            (None, None) => unreachable_columns(path)?,
        };
        make(
            state,
            t.get(row, line, ci)?,
            t.get(row, line, cp)?,
            coordinates,
            line,
        )
    })
}

/// The (already refused) case of neither mm nor pixel columns, as an error, not a panic.
fn unreachable_columns(path: &Path) -> Result<ImageCoordinates> {
    Err(Error::input_at(
        Location::file(path),
        "columns x_mm, y_mm (or col_px, row_px) missing",
    ))
}

/// Reads `eo_observations.csv`.
pub fn read_eo_observations(path: &Path) -> Result<Vec<EoObservationRow>> {
    let text = read_text(path)?;
    let t = Table::parse(path, text.as_str())?;
    let ci = t.col("image_id")?;
    let cols: Vec<usize> = EO_COLUMNS.iter().map(|n| t.col(n)).collect::<Result<_>>()?;
    t.map_rows(|line, row| {
        let mut values = [0.0; 6];
        let mut sigmas = [0.0; 6];
        // Angles and their σ's all given, or all empty (a centre-only observation).
        let given = [3, 4, 5, 9, 10, 11].map(|k| Table::has(row, cols[k]));
        let attitude = given.iter().any(|g| *g);
        let n = if attitude { 6 } else { 3 };
        for i in 0..n {
            values[i] = t.num(row, line, cols[i])?;
            sigmas[i] = t.sigma(row, line, cols[6 + i])?;
        }
        Ok(EoObservationRow {
            image_id: t.get(row, line, ci)?.to_string(),
            values,
            sigmas,
            attitude,
            line,
        })
    })
}

fn write_table<T>(
    path: &Path,
    header: &str,
    rows: &[T],
    row: impl Fn(&mut dyn Write, &T) -> std::io::Result<()>,
) -> Result<()> {
    write_atomic(path, |w| {
        writeln!(w, "{header}")?;
        for r in rows {
            row(w, r)?;
        }
        Ok(())
    })
}

/// Writes `images.csv` atomically.
pub fn write_images(path: &Path, rows: &[ImageRow]) -> Result<()> {
    write_table(
        path,
        "image_id,camera_id,strip_id,t_recorded_gps_s",
        rows,
        |w, r| {
            writeln!(
                w,
                "{},{},{},{}",
                r.image_id, r.camera_id, r.strip_id, r.t_recorded_gps_s
            )
        },
    )
}

/// Writes `image_points.csv` atomically, in mm (1e-9 mm) or pixels, as the first row is.
pub fn write_image_points(path: &Path, rows: &[ImagePointRow]) -> Result<()> {
    let pixels = matches!(
        rows.first().map(|r| r.coordinates),
        Some(ImageCoordinates::Px { .. })
    );
    let header = if pixels {
        "image_id,point_id,col_px,row_px"
    } else {
        "image_id,point_id,x_mm,y_mm"
    };
    write_table(path, header, rows, |w, r| {
        let (a, b) = match r.coordinates {
            ImageCoordinates::Mm { x, y } => (x, y),
            ImageCoordinates::Px { col, row } => (col, row),
        };
        writeln!(w, "{},{},{a:.9},{b:.9}", r.image_id, r.point_id)
    })
}

/// Writes `points.csv` atomically (coordinates to the µm, σ's as given).
pub fn write_points(path: &Path, rows: &[PointRow]) -> Result<()> {
    write_table(
        path,
        "point_id,kind,e_m,n_m,u_m,sigma_e_m,sigma_n_m,sigma_u_m",
        rows,
        |w, p| {
            let c = p.coords_m.map_or(",,".to_string(), |c| {
                format!("{:.6},{:.6},{:.6}", c[0], c[1], c[2])
            });
            let s = p
                .sigma_m
                .map_or(",,".to_string(), |s| format!("{},{},{}", s[0], s[1], s[2]));
            writeln!(w, "{},{},{c},{s}", p.point_id, p.kind.as_str())
        },
    )
}

/// Writes `eo_observations.csv` atomically.
pub fn write_eo_observations(path: &Path, rows: &[EoObservationRow]) -> Result<()> {
    let header = format!("image_id,{}", EO_COLUMNS.join(","));
    write_table(path, &header, rows, |w, r| {
        let (v, s) = (r.values, r.sigmas);
        let (a, sa) = if r.attitude {
            (
                format!("{:.10},{:.10},{:.10}", v[3], v[4], v[5]),
                format!("{},{},{}", s[3], s[4], s[5]),
            )
        } else {
            (",,".into(), ",,".into())
        };
        writeln!(
            w,
            "{},{:.6},{:.6},{:.6},{a},{},{},{},{sa}",
            r.image_id, v[0], v[1], v[2], s[0], s[1], s[2]
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_table_round_trips_through_its_writer_and_reader() {
        let dir = tempfile::tempdir().unwrap();
        let images = vec![ImageRow {
            image_id: "IMG_1".into(),
            camera_id: "cam1".into(),
            strip_id: "3".into(),
            t_recorded_gps_s: "1400000000.123456789".into(),
            line: 2,
        }];
        let p = dir.path().join("images.csv");
        write_images(&p, &images).unwrap();
        assert_eq!(read_images(&p).unwrap(), images);
        let points = vec![
            PointRow {
                point_id: "G1".into(),
                kind: PointKind::Gcp,
                coords_m: Some([1.5, -2.25, 100.125]),
                sigma_m: Some([0.02, 0.02, 0.03]),
                line: 2,
            },
            PointRow {
                point_id: "T1".into(),
                kind: PointKind::Tie,
                coords_m: None,
                sigma_m: None,
                line: 3,
            },
        ];
        let p = dir.path().join("points.csv");
        write_points(&p, &points).unwrap();
        assert_eq!(read_points(&p).unwrap(), points);
        for coordinates in [
            ImageCoordinates::Mm { x: 1.25, y: -3.5 },
            ImageCoordinates::Px {
                col: 1024.5,
                row: 7.0,
            },
        ] {
            let ips = vec![ImagePointRow {
                image_id: "IMG_1".into(),
                point_id: "G1".into(),
                coordinates,
                line: 2,
            }];
            let p = dir.path().join("image_points.csv");
            write_image_points(&p, &ips).unwrap();
            assert_eq!(read_image_points(&p).unwrap(), ips);
        }
        let eo = vec![
            EoObservationRow {
                image_id: "IMG_1".into(),
                values: [10.0, 20.0, 1500.0, 0.5, -0.25, 90.0],
                sigmas: [0.1, 0.1, 0.2, 5.0, 5.0, 8.0],
                attitude: true,
                line: 2,
            },
            EoObservationRow {
                image_id: "IMG_2".into(),
                values: [11.0, 21.0, 1501.0, 0.0, 0.0, 0.0],
                sigmas: [0.1, 0.1, 0.2, 0.0, 0.0, 0.0],
                attitude: false,
                line: 3,
            },
        ];
        let p = dir.path().join("eo.csv");
        write_eo_observations(&p, &eo).unwrap();
        assert_eq!(read_eo_observations(&p).unwrap(), eo);
    }

    #[test]
    fn bad_rows_name_file_line_and_column() {
        let p = Path::new("points.csv");
        let e = parse_points(p, "point_id,kind,e_m,n_m,u_m\nA,gcp,1,2,3\n")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "points.csv, line 2: field 'sigma_e_m': control point 'A' needs sigma_e_m, sigma_n_m, sigma_u_m"
        );
        let e = parse_points(p, "point_id,kind,e_m,n_m,u_m\nA,road,1,2,3\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2") && e.contains("'kind'"), "{e}");
        let text = "point_id,kind,e_m,n_m,u_m,sigma_e_m,sigma_n_m,sigma_u_m\n# c\nA,gcp,1,2,3,0.1,-1,0.1\n";
        let e = parse_points(p, text).unwrap_err().to_string();
        assert!(e.contains("line 3") && e.contains("sigma_n_m"), "{e}");
        let e = parse_image_points(
            Path::new("ip.csv"),
            "image_id,point_id,x_mm,y_mm\na,b,1,inf\n",
        )
        .unwrap_err()
        .to_string();
        assert_eq!(e, "ip.csv, line 2: field 'y_mm': not finite");
        let e = parse_images(Path::new("im.csv"), "image_id,camera_id\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("strip_id") && e.contains("line 1"), "{e}");
    }

    /// `image_points.csv` text of `n` rows (point by point, as a simulator writes), with a
    /// comment line every 1000 rows.
    fn many_image_points(n: usize) -> String {
        let mut t = String::from("# measured\nimage_id,point_id,x_mm,y_mm\n");
        for k in 0..n {
            if k % 1000 == 999 {
                t.push_str("# strip end\n");
            }
            t.push_str(&format!(
                "IMG_{:04},P{},{}.5,-{}.25\n",
                k % 7,
                k / 7,
                k % 100,
                k % 31
            ));
        }
        t
    }

    #[test]
    fn a_table_of_many_chunks_reads_in_file_order_with_true_lines() {
        let p = Path::new("image_points.csv");
        let text = many_image_points(150_000);
        assert!(text.len() > 3 * crate::io::text::CHUNK_BYTES);
        let rows = parse_image_points(p, &text).unwrap();
        assert_eq!(rows.len(), 150_000);
        // Every row as a serial reading of the lines gives it.
        let serial: Vec<(usize, &str)> = data_lines(&text, Some("#")).skip(1).collect();
        for (r, (line, l)) in rows.iter().zip(&serial) {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(r.line, *line);
            assert_eq!((r.image_id.as_str(), r.point_id.as_str()), (f[0], f[1]));
            assert_eq!(
                r.coordinates,
                ImageCoordinates::Mm {
                    x: f[2].parse().unwrap(),
                    y: f[3].parse().unwrap()
                }
            );
        }
        // Resolved ids (with the cache of the last id) agree with the strings.
        let image_of = |id: &str| id.strip_prefix("IMG_").and_then(|k| k.parse().ok());
        let point_of = |id: &str| id.strip_prefix('P').and_then(|k| k.parse().ok());
        let path = std::env::temp_dir().join(format!("syncal-ip-{}.csv", std::process::id()));
        std::fs::write(&path, &text).unwrap();
        let resolved = read_image_points_resolved(&path, &image_of, &point_of).unwrap();
        for (r, s) in resolved.iter().zip(&rows) {
            assert_eq!(Some(r.image), image_of(&s.image_id));
            assert_eq!(Some(r.point), point_of(&s.point_id));
            assert_eq!((r.line, r.coordinates), (s.line, s.coordinates));
        }
        // Two bad rows in different chunks, the later one first in the chunk order of
        // work: the first in the file is named.
        let lines: Vec<&str> = text.lines().collect();
        let mut bad = lines.clone();
        let (first, second) = (120_000, 40_000 + 1_000_000 / 40);
        let (l1, l2) = (first.min(second), first.max(second));
        let broken = |l: &str, v: &str| {
            let mut f: Vec<&str> = l.split(',').collect();
            f[2] = v;
            f.join(",")
        };
        let b2 = broken(lines[l2 - 1], "2.x");
        let b1 = broken(lines[l1 - 1], "1.x");
        bad[l2 - 1] = &b2;
        bad[l1 - 1] = &b1;
        let e = parse_image_points(p, &bad.join("\n"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(&format!("image_points.csv, line {l1}")) && e.contains("'1.x'"),
            "{e}"
        );
        // An unknown id deep in the file is named at its line.
        std::fs::write(
            &path,
            bad.join("\n").replace("1.x", "1.5").replace("2.x", "2.5"),
        )
        .unwrap();
        let no_p9000 = |id: &str| point_of(id).filter(|&k: &usize| k != 9_000);
        let e = read_image_points_resolved(&path, &image_of, &no_p9000)
            .unwrap_err()
            .to_string();
        let line_9000 = serial
            .iter()
            .find(|(_, l)| l.contains(",P9000,"))
            .unwrap()
            .0;
        assert!(
            e.contains(&format!("line {line_9000}")) && e.contains("P9000"),
            "{e}"
        );
        std::fs::remove_file(&path).unwrap();
    }
}
