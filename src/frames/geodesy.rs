//! WGS84 geodesy: geodetic ↔ ECEF ↔ local ENU at a block origin, radii of curvature.
//!
//! Ellipsoid: a = 6 378 137 m, f = 1 / 298.257 223 563, e² = f (2 − f).
//!
//! - Prime-vertical radius N(φ) = a / √(1 − e² sin²φ); meridian radius
//!   M(φ) = a (1 − e²) / (1 − e² sin²φ)^{3/2}.
//! - Geodetic → ECEF: X = (N + h) cos φ cos λ, Y = (N + h) cos φ sin λ,
//!   Z = (N (1 − e²) + h) sin φ.
//! - ECEF → geodetic: Bowring's parametric start followed by Newton-style fixed-point
//!   iterations on φ until |Δφ| < 1e-14 rad (sub-micrometre), h from the normal.
//! - Mapping frame l (docs/CONVENTIONS.md §2): east-north-up Cartesian at the origin (φ0, λ0, h0):
//!   x^l = R_e^l(φ0, λ0) (X^e − X0^e), with R_e^l's rows the east, north and up unit
//!   vectors of the origin expressed in ECEF.

use nalgebra::{Matrix3, Vector3};

/// WGS84 semi-major axis (m).
pub const WGS84_A_M: f64 = 6_378_137.0;
/// WGS84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// WGS84 first eccentricity squared.
pub const WGS84_E2: f64 = WGS84_F * (2.0 - WGS84_F);
/// WGS84 semi-minor axis (m).
pub const WGS84_B_M: f64 = WGS84_A_M * (1.0 - WGS84_F);
/// Earth rotation rate (rad/s), docs/CONVENTIONS.md §5.
pub const EARTH_RATE_RADPS: f64 = 7.292_115e-5;

/// A geodetic position on WGS84 (radians, metres).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Geodetic {
    pub lat_rad: f64,
    pub lon_rad: f64,
    pub h_m: f64,
}

impl Geodetic {
    /// Latitude within ±90°, longitude within ±360°, height finite and within
    /// [−12 km, 10 000 km]: a position on or near the Earth.
    pub fn check(&self) -> Result<(), String> {
        let (lat, lon) = (self.lat_rad.to_degrees(), self.lon_rad.to_degrees());
        if lat.is_nan() || lat.abs() > 90.0 {
            return Err(format!("latitude {lat}° is outside ±90°"));
        }
        if lon.is_nan() || lon.abs() > 360.0 {
            return Err(format!("longitude {lon}° is outside ±360°"));
        }
        if !(self.h_m.is_finite() && (-12_000.0..=1e7).contains(&self.h_m)) {
            return Err(format!("height {} m is not a height on Earth", self.h_m));
        }
        Ok(())
    }

    /// Parses `lat_deg,lon_deg,h_m` (a mapping-frame origin on a command line), checked
    /// as [`Self::check`] does.
    pub fn parse_lat_lon_h(text: &str) -> Result<Self, String> {
        let v: Vec<f64> = text
            .split(',')
            .map(|s| s.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| format!("'{text}' is not lat_deg,lon_deg,h_m"))?;
        let [lat, lon, h] = v.as_slice() else {
            return Err(format!("'{text}' is not lat_deg,lon_deg,h_m"));
        };
        let g = Geodetic::from_deg(*lat, *lon, *h);
        g.check().map_err(|e| format!("'{text}': {e}"))?;
        Ok(g)
    }

    /// From degrees and metres.
    pub fn from_deg(lat_deg: f64, lon_deg: f64, h_m: f64) -> Self {
        Geodetic {
            lat_rad: lat_deg.to_radians(),
            lon_rad: lon_deg.to_radians(),
            h_m,
        }
    }
}

/// Prime-vertical radius of curvature N(φ) (m).
pub fn prime_vertical_radius_m(lat_rad: f64) -> f64 {
    let s = lat_rad.sin();
    WGS84_A_M / (1.0 - WGS84_E2 * s * s).sqrt()
}

/// Meridian radius of curvature M(φ) (m).
pub fn meridian_radius_m(lat_rad: f64) -> f64 {
    let s = lat_rad.sin();
    let w2 = 1.0 - WGS84_E2 * s * s;
    WGS84_A_M * (1.0 - WGS84_E2) / (w2 * w2.sqrt())
}

/// Geodetic → ECEF (m).
pub fn geodetic_to_ecef(p: &Geodetic) -> Vector3<f64> {
    let n = prime_vertical_radius_m(p.lat_rad);
    let (slat, clat) = p.lat_rad.sin_cos();
    let (slon, clon) = p.lon_rad.sin_cos();
    Vector3::new(
        (n + p.h_m) * clat * clon,
        (n + p.h_m) * clat * slon,
        (n * (1.0 - WGS84_E2) + p.h_m) * slat,
    )
}

/// ECEF (m) → geodetic. Valid everywhere except within a few km of the Earth's centre.
pub fn ecef_to_geodetic(x: &Vector3<f64>) -> Geodetic {
    let p = (x[0] * x[0] + x[1] * x[1]).sqrt();
    let lon = x[1].atan2(x[0]);
    if p < 1e-9 {
        // On the polar axis.
        let lat = if x[2] >= 0.0 {
            std::f64::consts::FRAC_PI_2
        } else {
            -std::f64::consts::FRAC_PI_2
        };
        return Geodetic {
            lat_rad: lat,
            lon_rad: 0.0,
            h_m: x[2].abs() - WGS84_B_M,
        };
    }
    // Bowring's start.
    let ep2 = WGS84_E2 / (1.0 - WGS84_E2);
    let theta = (x[2] * WGS84_A_M).atan2(p * WGS84_B_M);
    let (st, ct) = theta.sin_cos();
    let mut lat =
        (x[2] + ep2 * WGS84_B_M * st * st * st).atan2(p - WGS84_E2 * WGS84_A_M * ct * ct * ct);
    for _ in 0..5 {
        let n = prime_vertical_radius_m(lat);
        let h = p / lat.cos() - n;
        let next = (x[2] / p / (1.0 - WGS84_E2 * n / (n + h))).atan();
        let done = (next - lat).abs() < 1e-14;
        lat = next;
        if done {
            break;
        }
    }
    let (slat, clat) = lat.sin_cos();
    let n = prime_vertical_radius_m(lat);
    // Height along the normal, well conditioned at all latitudes.
    let h = p * clat + x[2] * slat - WGS84_A_M * WGS84_A_M / n;
    Geodetic {
        lat_rad: lat,
        lon_rad: lon,
        h_m: h,
    }
}

/// R_e^l at a point: rows are its east, north and up unit vectors in ECEF.
pub fn enu_from_ecef(lat_rad: f64, lon_rad: f64) -> Matrix3<f64> {
    let (slat, clat) = lat_rad.sin_cos();
    let (slon, clon) = lon_rad.sin_cos();
    Matrix3::new(
        -slon,
        clon,
        0.0,
        -slat * clon,
        -slat * slon,
        clat,
        clat * clon,
        clat * slon,
        slat,
    )
}

/// R_e^{l'} at a point: rows are its north, east and down unit vectors in ECEF.
pub fn ned_from_ecef(lat_rad: f64, lon_rad: f64) -> Matrix3<f64> {
    let (slat, clat) = lat_rad.sin_cos();
    let (slon, clon) = lon_rad.sin_cos();
    Matrix3::new(
        -slat * clon,
        -slat * slon,
        clat,
        -slon,
        clon,
        0.0,
        -clat * clon,
        -clat * slon,
        -slat,
    )
}

/// The mapping frame l: local Cartesian east-north-up at a block origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MappingFrame {
    pub origin: Geodetic,
    origin_ecef_m: Vector3<f64>,
    map_from_ecef: Matrix3<f64>,
}

impl MappingFrame {
    pub fn new(origin: Geodetic) -> Self {
        MappingFrame {
            origin,
            origin_ecef_m: geodetic_to_ecef(&origin),
            map_from_ecef: enu_from_ecef(origin.lat_rad, origin.lon_rad),
        }
    }

    /// R_e^l at the origin.
    pub fn map_from_ecef(&self) -> &Matrix3<f64> {
        &self.map_from_ecef
    }

    /// ECEF position (m) → mapping-frame ENU (m).
    pub fn ecef_to_map(&self, x_ecef_m: &Vector3<f64>) -> Vector3<f64> {
        self.map_from_ecef * (x_ecef_m - self.origin_ecef_m)
    }

    /// Mapping-frame ENU (m) → ECEF (m).
    pub fn map_to_ecef(&self, x_map_m: &Vector3<f64>) -> Vector3<f64> {
        self.origin_ecef_m + self.map_from_ecef.transpose() * x_map_m
    }

    /// Geodetic → mapping frame.
    pub fn geodetic_to_map(&self, p: &Geodetic) -> Vector3<f64> {
        self.ecef_to_map(&geodetic_to_ecef(p))
    }

    /// Mapping frame → geodetic.
    pub fn map_to_geodetic(&self, x_map_m: &Vector3<f64>) -> Geodetic {
        ecef_to_geodetic(&self.map_to_ecef(x_map_m))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dms(d: f64, m: f64, s: f64) -> f64 {
        d + m / 60.0 + s / 3600.0
    }

    /// IOGP Guidance Note 7-2, §2.2.1 worked example (geographic ↔ geocentric, WGS 84
    /// ellipsoid): φ = 53°48'33.820"N, λ = 2°07'46.380"E, h = 73.0 m ↔
    /// X = 3 771 793.968, Y = 140 253.342, Z = 5 124 304.349 m.
    #[test]
    fn iogp_geocentric_example_to_the_millimetre() {
        let p = Geodetic::from_deg(dms(53.0, 48.0, 33.820), dms(2.0, 7.0, 46.380), 73.0);
        let x = geodetic_to_ecef(&p);
        assert!((x[0] - 3_771_793.968).abs() < 1e-3, "X {}", x[0]);
        assert!((x[1] - 140_253.342).abs() < 1e-3, "Y {}", x[1]);
        assert!((x[2] - 5_124_304.349).abs() < 1e-3, "Z {}", x[2]);
        let back = ecef_to_geodetic(&Vector3::new(3_771_793.968, 140_253.342, 5_124_304.349));
        // 0.0005" of arc ≈ 1.5 cm, the example's rounding; compare to 1e-8 deg ≈ 1 mm.
        assert!((back.lat_rad.to_degrees() - dms(53.0, 48.0, 33.820)).abs() < 1e-7);
        assert!((back.lon_rad.to_degrees() - dms(2.0, 7.0, 46.380)).abs() < 1e-7);
        assert!((back.h_m - 73.0).abs() < 2e-3);
    }

    /// IOGP Guidance Note 7-2, §2.2.3 worked example (geocentric ↔ topocentric): origin
    /// φ0 = 55°N, λ0 = 5°E, h0 = 200 m; the point above gives U = −189 013.869 (east),
    /// V = −128 642.040 (north), W = −4 220.171 m (up).
    #[test]
    fn iogp_topocentric_example_to_the_millimetre() {
        let frame = MappingFrame::new(Geodetic::from_deg(55.0, 5.0, 200.0));
        let enu = frame.ecef_to_map(&Vector3::new(3_771_793.968, 140_253.342, 5_124_304.349));
        assert!((enu[0] - -189_013.869).abs() < 1e-3, "E {}", enu[0]);
        assert!((enu[1] - -128_642.040).abs() < 1e-3, "N {}", enu[1]);
        assert!((enu[2] - -4_220.171).abs() < 1e-3, "U {}", enu[2]);
        let back = frame.map_to_ecef(&enu);
        assert!((back - Vector3::new(3_771_793.968, 140_253.342, 5_124_304.349)).norm() < 1e-6);
    }

    #[test]
    fn special_points_and_radii() {
        let eq = geodetic_to_ecef(&Geodetic::from_deg(0.0, 0.0, 0.0));
        assert!((eq - Vector3::new(WGS84_A_M, 0.0, 0.0)).norm() < 1e-9);
        let pole = geodetic_to_ecef(&Geodetic::from_deg(90.0, 0.0, 0.0));
        assert!((pole[2] - 6_356_752.314_245).abs() < 1e-6);
        // Radii: N = a, M = a(1 − e²) = 6 335 439.327 m at the equator; M = N = a²/b at the poles.
        assert!((prime_vertical_radius_m(0.0) - WGS84_A_M).abs() < 1e-9);
        assert!((meridian_radius_m(0.0) - 6_335_439.327).abs() < 1e-3);
        let polar = std::f64::consts::FRAC_PI_2;
        assert!((meridian_radius_m(polar) - 6_399_593.626).abs() < 1e-3);
        assert!((prime_vertical_radius_m(polar) - 6_399_593.626).abs() < 1e-3);
    }

    #[test]
    fn ecef_round_trip_everywhere_to_a_micrometre() {
        for lat in [-89.999, -60.0, -12.3, 0.0, 0.5, 37.7648, 80.0, 89.9999] {
            for lon in [-179.9, -71.147, 0.0, 18.6, 123.0] {
                for h in [-100.0, 0.0, 1200.0, 6992.0, 35_000.0] {
                    let p = Geodetic::from_deg(lat, lon, h);
                    let x = geodetic_to_ecef(&p);
                    let q = ecef_to_geodetic(&x);
                    let y = geodetic_to_ecef(&q);
                    assert!((x - y).norm() < 1e-6, "{lat} {lon} {h}: {}", (x - y).norm());
                    assert!((q.h_m - h).abs() < 1e-6);
                }
            }
        }
    }

    #[test]
    fn enu_and_ned_rotations_are_orthonormal_and_related_by_the_swap() {
        let r_enu = enu_from_ecef(0.7, -2.1);
        let r_ned = ned_from_ecef(0.7, -2.1);
        assert!((r_enu * r_enu.transpose() - Matrix3::identity()).norm() < 1e-15);
        let swap = Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0);
        assert!((swap * r_ned - r_enu).norm() < 1e-15);
    }
}
