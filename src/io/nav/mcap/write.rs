//! Writing a trajectory as a ROS 2 MCAP log: `sensor_msgs/msg/NavSatFix` (position),
//! `sensor_msgs/msg/Imu` (orientation, angular velocity) and
//! `geometry_msgs/msg/TwistStamped` (velocity), CDR little-endian (XCDR1, alignment
//! from byte 4), schemas as `ros2msg` text, zstd chunks.
//!
//! Conventions at this border (ROS REP 103/105):
//! - NavSatFix: latitude/longitude (deg), ellipsoidal altitude (m), ENU covariance (m²).
//! - Imu: orientation q of the body frame FLU (`base_link`) in ENU:
//!   R_FLU^ENU = R_NED^ENU · R_b'^l' · R_FLU^FRD with R_NED^ENU the NED↔ENU swap and
//!   R_FLU^FRD = diag(1, −1, −1); angular velocity (the gyro, inertial rate) in FLU.
//! - TwistStamped: linear velocity in ENU (frame `enu`), angular velocity in FLU.
//! - Header stamps and log_time: UTC as Unix nanoseconds (GPS time − leap seconds).

use crate::error::{Error, Result};
use crate::frames::rotation::{body_frd_from_body_flu, map_from_nav_constant};
use crate::frames::{Geodetic, GpsTime, HeadingPitchRoll};
use crate::io::atomic::write_atomic;
use nalgebra::{UnitQuaternion, Vector3};
use std::collections::BTreeMap;
use std::path::Path;

/// A CDR (XCDR1, little-endian) writer; alignment counts from the byte after the
/// 4-byte encapsulation header.
pub struct Cdr {
    buf: Vec<u8>,
}

impl Default for Cdr {
    fn default() -> Self {
        Cdr::new()
    }
}

impl Cdr {
    pub fn new() -> Self {
        Cdr {
            buf: vec![0x00, 0x01, 0x00, 0x00],
        }
    }
    fn align(&mut self, n: usize) {
        while (self.buf.len() - 4) % n != 0 {
            self.buf.push(0);
        }
    }
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    pub fn i8(&mut self, v: i8) {
        self.buf.push(v as u8);
    }
    pub fn u16(&mut self, v: u16) {
        self.align(2);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn f32(&mut self, v: f32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn u64(&mut self, v: u64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }
    /// std_msgs/Header (ROS 2: stamp, frame_id).
    pub fn header(&mut self, unix_ns: i64, frame_id: &str) {
        self.i32(unix_ns.div_euclid(1_000_000_000) as i32);
        self.u32(unix_ns.rem_euclid(1_000_000_000) as u32);
        self.string(frame_id);
    }
    pub fn into_bytes(self) -> Vec<u8> {
        self.buf
    }
}

const SEP: &str =
    "================================================================================";

fn schema(top: &str, deps: &[(&str, &str)]) -> String {
    let mut s = top.to_string();
    for (name, text) in deps {
        s += &format!("{SEP}\nMSG: {name}\n{text}");
    }
    s
}

const HEADER: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";
const TIME: &str = "int32 sec\nuint32 nanosec\n";
const VECTOR3: &str = "float64 x\nfloat64 y\nfloat64 z\n";

/// The ros2msg schema texts of the three message types.
pub fn schemas() -> [(&'static str, String); 3] {
    [
        (
            "sensor_msgs/msg/NavSatFix",
            schema(
                "std_msgs/Header header\nsensor_msgs/NavSatStatus status\nfloat64 latitude\nfloat64 longitude\nfloat64 altitude\nfloat64[9] position_covariance\nuint8 position_covariance_type\n",
                &[
                    ("std_msgs/Header", HEADER),
                    ("builtin_interfaces/Time", TIME),
                    ("sensor_msgs/NavSatStatus", "int8 status\nuint16 service\n"),
                ],
            ),
        ),
        (
            "sensor_msgs/msg/Imu",
            schema(
                "std_msgs/Header header\ngeometry_msgs/Quaternion orientation\nfloat64[9] orientation_covariance\ngeometry_msgs/Vector3 angular_velocity\nfloat64[9] angular_velocity_covariance\ngeometry_msgs/Vector3 linear_acceleration\nfloat64[9] linear_acceleration_covariance\n",
                &[
                    ("std_msgs/Header", HEADER),
                    ("builtin_interfaces/Time", TIME),
                    ("geometry_msgs/Quaternion", "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n"),
                    ("geometry_msgs/Vector3", VECTOR3),
                ],
            ),
        ),
        (
            "geometry_msgs/msg/TwistStamped",
            schema(
                "std_msgs/Header header\ngeometry_msgs/Twist twist\n",
                &[
                    ("std_msgs/Header", HEADER),
                    ("builtin_interfaces/Time", TIME),
                    ("geometry_msgs/Twist", "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n"),
                    ("geometry_msgs/Vector3", VECTOR3),
                ],
            ),
        ),
    ]
}

/// The ROS orientation (FLU body in ENU) of an INS attitude.
pub fn ros_orientation(att: &HeadingPitchRoll) -> UnitQuaternion<f64> {
    let r = map_from_nav_constant() * att.nav_from_body() * body_frd_from_body_flu();
    // A rotation by construction: the closed form, not the iterative fit.
    UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(r))
}

/// A `sensor_msgs/msg/NavSatFix` payload: GBAS fix, diagonal ENU covariance from σ (m).
pub fn navsatfix_cdr(unix_ns: i64, frame: &str, p: &Geodetic, sigma_m: [f64; 3]) -> Vec<u8> {
    let mut c = Cdr::new();
    c.header(unix_ns, frame);
    c.i8(2); // GBAS_FIX
    c.u16(1);
    c.f64(p.lat_rad.to_degrees());
    c.f64(p.lon_rad.to_degrees());
    c.f64(p.h_m);
    for k in 0..9 {
        c.f64(if k % 4 == 0 {
            sigma_m[k / 4] * sigma_m[k / 4]
        } else {
            0.0
        });
    }
    c.u8(2); // DIAGONAL_KNOWN
    c.into_bytes()
}

/// A `sensor_msgs/msg/Imu` payload: orientation (FLU in ENU) and angular velocity (FLU) of
/// an INS attitude and gyro rate in b'; linear acceleration marked not provided (REP 145).
pub fn imu_cdr(
    unix_ns: i64,
    frame: &str,
    att: &HeadingPitchRoll,
    gyro_radps: &Vector3<f64>,
) -> Vec<u8> {
    let mut c = Cdr::new();
    c.header(unix_ns, frame);
    let q = ros_orientation(att);
    for x in [q.i, q.j, q.k, q.w] {
        c.f64(x);
    }
    for _ in 0..9 {
        c.f64(0.0);
    }
    for x in (body_frd_from_body_flu() * gyro_radps).iter() {
        c.f64(*x);
    }
    for _ in 0..12 {
        c.f64(0.0);
    }
    c.f64(-1.0);
    for _ in 0..8 {
        c.f64(0.0);
    }
    c.into_bytes()
}

/// One trajectory sample to write.
pub struct NavSample {
    pub t: GpsTime,
    pub position: Geodetic,
    pub velocity_ned_mps: Vector3<f64>,
    pub attitude: HeadingPitchRoll,
    pub gyro_radps: Vector3<f64>,
}

/// Writes `/gnss/fix` and `/gnss/velocity` every `gnss_every`-th sample and `/imu/data`
/// at every sample, atomically.
pub fn write_ros2(
    path: &Path,
    samples: &[NavSample],
    gnss_every: usize,
    position_sigma_m: [f64; 3],
) -> Result<()> {
    let mcap_err = |e: mcap::McapError| Error::Config(format!("{}: MCAP: {e}", path.display()));
    let mut bytes = std::io::Cursor::new(Vec::new());
    {
        let mut w = mcap::WriteOptions::new()
            .profile("ros2")
            .compression(Some(mcap::Compression::Zstd))
            .create(&mut bytes)
            .map_err(mcap_err)?;
        let sch = schemas();
        let mut chans = Vec::new();
        for ((name, text), topic) in sch.iter().zip(["/gnss/fix", "/imu/data", "/gnss/velocity"]) {
            let sid = w
                .add_schema(name, "ros2msg", text.as_bytes())
                .map_err(mcap_err)?;
            chans.push(
                w.add_channel(sid, topic, "cdr", &BTreeMap::new())
                    .map_err(mcap_err)?,
            );
        }
        let mut seq = [0u32; 3];
        let flu = body_frd_from_body_flu();
        for (i, s) in samples.iter().enumerate() {
            let ns = s.t.to_unix_ns();
            let t = ns.max(0) as u64;
            let mut put = |k: usize, data: Vec<u8>, w: &mut mcap::Writer<_>| -> Result<()> {
                seq[k] += 1;
                w.write_to_known_channel(
                    &mcap::records::MessageHeader {
                        channel_id: chans[k],
                        sequence: seq[k],
                        log_time: t,
                        publish_time: t,
                    },
                    &data,
                )
                .map_err(mcap_err)
            };
            if i % gnss_every.max(1) == 0 {
                let fix = navsatfix_cdr(ns, "gnss", &s.position, position_sigma_m);
                put(0, fix, &mut w)?;
                let mut c = Cdr::new();
                c.header(ns, "enu");
                let v = s.velocity_ned_mps;
                for x in [v[1], v[0], -v[2]] {
                    c.f64(x);
                }
                let wf = flu * s.gyro_radps;
                for x in [wf[0], wf[1], wf[2]] {
                    c.f64(x);
                }
                put(2, c.into_bytes(), &mut w)?;
            }
            let imu = imu_cdr(ns, "base_link", &s.attitude, &s.gyro_radps);
            put(1, imu, &mut w)?;
        }
        w.finish().map_err(mcap_err)?;
    }
    let data = bytes.into_inner();
    write_atomic(path, |f| f.write_all(&data))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cdr_aligns_from_the_byte_after_the_header() {
        let mut c = Cdr::new();
        c.header(1_432_235_498_039_089_918, "/gps");
        c.i8(1);
        c.u16(1);
        c.f64(42.375812);
        let b = c.into_bytes();
        // docs/FORMATS.md §5.1: the husky NavSatFix: frame_id at P12, status P17, service P18, latitude P24.
        assert_eq!(&b[..4], &[0, 1, 0, 0]);
        assert_eq!(&b[4 + 8..4 + 12], &5u32.to_le_bytes());
        assert_eq!(&b[4 + 12..4 + 17], b"/gps\0");
        assert_eq!(b[4 + 17], 1);
        assert_eq!(&b[4 + 18..4 + 20], &1u16.to_le_bytes());
        assert_eq!(&b[4 + 24..4 + 32], &42.375812f64.to_le_bytes());
    }

    #[test]
    fn ros_orientation_of_a_level_eastward_vehicle_is_identity() {
        // Heading 90° (east) level: FLU x = east, y = north, z = up — the ENU axes.
        let q = ros_orientation(&HeadingPitchRoll::new(
            std::f64::consts::FRAC_PI_2,
            0.0,
            0.0,
        ));
        assert!(q.angle() < 1e-12, "{q:?}");
    }
}
