//! The message table: which message types feed which trajectory fields, the field paths
//! they are read from, and their conversion to the project's conventions.
//!
//! A new message type is one [`MessageKind`] entry: its schema name, encoding family, the paths
//! (decoded by the schema-driven decoders) and a conversion of those numbers.
//!
//! Conventions at this border (docs/CONVENTIONS.md §2, §7: l' = NED, b' = forward-right-down):
//! - **ROS REP 103/105** (`sensor_msgs/Imu`, `nav_msgs/Odometry`, `foxglove.PoseInFrame`):
//!   the orientation q maps the body frame FLU into an ENU world frame, so
//!   R_b'^l' = S · R(q) · D with S the ENU↔NED swap [[0,1,0],[1,0,0],[0,0,−1]] and
//!   D = diag(1, −1, −1); angular velocity ω_b' = D ω_FLU. `Odometry` twist is in the child
//!   (body) frame: v_b' = D v_FLU, turned into NED with the trajectory's attitude (from
//!   whichever topic gives it), v_NED = R_b'^l' v_b'; its orientation is ENU-aligned only
//!   as far as the odom frame is (REP 105), which the output says.
//! - **ENU velocities** (`TwistStamped`, `TwistWithCovarianceStamped` — u-blox
//!   `/gps/fix_velocity` —, `foxglove.LocationFix.velocity`): v_NED = S v_ENU.
//! - **NovAtel** (`INSPVA`, `INSPVAX`, `CORRIMU`): vehicle frame x right, y forward, z up;
//!   azimuth clockwise from north about −z, then pitch right-handed about x (nose up), then
//!   roll right-handed about y (right wing down). The axes of this sequence are those of
//!   the aviation R3(ψ) R2(ϑ) R1(γ) in FRD, so ψ = azimuth, ϑ = pitch, γ = roll (tested).
//!   Velocities north/east/up → NED. INSPVA heights are ellipsoidal; INSPVAX heights are
//!   above MSL and carry the undulation, h = height + undulation (checked against BESTPOS
//!   and NavSatFix of the driver's own capture). `CORRIMU` carries angle *increments* (rad per
//!   logging interval) about x (pitch), y (roll), z (yaw): ω_b' = (roll, pitch, −yaw)/Δt,
//!   Δt the interval between consecutive messages; they exclude Earth rotation, which
//!   the assembler adds back from the attitude (ω_ie^b' = R_l'^b' ω_ie^l').
//! - **Time**: ROS stamps (`sec`, `nanosec`) are Unix UTC; NovAtel's `nov_header` carries
//!   the GNSS time (week + ms), which is the message's own epoch.
//! - `NavSatFix` with `status.status < 0` (no fix) and Imu fields whose covariance[0] is
//!   −1 ("not provided", REP 145) give no value.

use crate::frames::rotation::unit_quaternion;
use crate::frames::time::CalendarScale;
use crate::frames::{Geodetic, GpsTime, HeadingPitchRoll};
use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion, Vector3};

/// Trajectory fields a message can feed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Field {
    Position,
    Attitude,
    Rates,
    Velocity,
}

impl Field {
    pub const ALL: [Field; 4] = [
        Field::Position,
        Field::Attitude,
        Field::Rates,
        Field::Velocity,
    ];
    pub fn as_str(self) -> &'static str {
        match self {
            Field::Position => "position",
            Field::Attitude => "attitude",
            Field::Rates => "rates",
            Field::Velocity => "velocity",
        }
    }
}

/// Which decoder family a kind is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Family {
    /// ROS 2: schema `ros2msg`, message encoding `cdr`.
    Ros2,
    /// Foxglove JSON: schema `jsonschema`, message encoding `json`.
    Json,
    /// Foxglove protobuf: schema `protobuf`, message encoding `protobuf`.
    Protobuf,
}

/// What one message gives, in the project's conventions.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Sample {
    /// `header.stamp` (Unix ns, UTC).
    pub header_unix_ns: Option<i64>,
    /// The message's own time stamp when it is not the header (TimeReference `time_ref`,
    /// Foxglove `timestamp`), Unix ns, UTC.
    pub own_unix_ns: Option<i64>,
    /// GNSS time carried in the message.
    pub gps: Option<GpsTime>,
    pub position: Option<Geodetic>,
    /// R_b'^l'.
    pub attitude: Option<UnitQuaternion<f64>>,
    /// The orientation quaternion as read, when the message carries one (its norm's
    /// deviation for a note, or why it was refused).
    pub orientation: Orientation,
    pub rates_radps: Option<Vector3<f64>>,
    /// Angle increments in b' over the interval ending at this message (NovAtel CORRIMU).
    pub increments_rad: Option<Vector3<f64>>,
    pub velocity_ned_mps: Option<Vector3<f64>>,
    /// Velocity in b' (Odometry twist), turned into NED with the trajectory's attitude.
    pub velocity_body_mps: Option<Vector3<f64>>,
}

impl Sample {
    /// No time stamp of any kind and no value: a message with nothing to give.
    pub fn is_void(&self) -> bool {
        self.header_unix_ns.is_none()
            && self.own_unix_ns.is_none()
            && self.gps.is_none()
            && self.position.is_none()
            && self.attitude.is_none()
            && self.rates_radps.is_none()
            && self.increments_rad.is_none()
            && self.velocity_ned_mps.is_none()
            && self.velocity_body_mps.is_none()
    }
}

/// One entry of the table.
pub struct MessageKind {
    /// Normalized schema name (`pkg/Type` for ROS, `foxglove.X` for Foxglove).
    pub schema: &'static str,
    pub family: Family,
    pub feeds: &'static [Field],
    /// Numeric field paths, in the order `convert` reads them.
    pub paths: &'static [&'static str],
    /// String paths reported with the topic (frame ids).
    pub frames: &'static [&'static str],
    pub convert: fn(&[f64]) -> Sample,
    /// Conventions applied, for the output notes.
    pub note: &'static str,
}

/// S: ENU ↔ NED.
fn swap() -> Matrix3<f64> {
    Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0)
}

/// D: FLU ↔ FRD.
fn flip() -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0))
}

/// R_b'^l' of a unit quaternion of the FLU body in ENU (REP 103).
pub fn nav_from_flu_in_enu(q: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    // S and D are half turns: about (1, 1, 0)/√2 and about x.
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let s = UnitQuaternion::new_unchecked(Quaternion::new(0.0, h, h, 0.0));
    let d = UnitQuaternion::new_unchecked(Quaternion::new(0.0, 1.0, 0.0, 0.0));
    s * q * d
}

/// A message's orientation quaternion (x, y, z, w as ROS orders them): R_b'^l' through the
/// one quaternion intake ([`unit_quaternion`]), the norm's deviation kept for the reader's
/// note, or the reason it is refused. An all-zero quaternion is ROS' "no orientation"
/// (REP 145 drivers publish it with covariance −1): no attitude, not an error.
fn orientation_of(x: f64, y: f64, z: f64, w: f64) -> Orientation {
    if [x, y, z, w].iter().all(|c| *c == 0.0) {
        return Orientation::None;
    }
    match unit_quaternion(w, x, y, z) {
        Ok((q, deviation)) => Orientation::Read {
            nav_from_body: nav_from_flu_in_enu(&q),
            deviation,
        },
        Err(e) => Orientation::Refused(e),
    }
}

/// What a message's orientation gave.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Orientation {
    #[default]
    None,
    /// R_b'^l', and |‖q‖ − 1| of the quaternion as the message carried it.
    Read {
        nav_from_body: UnitQuaternion<f64>,
        deviation: f64,
    },
    /// Not a unit quaternion: why.
    Refused(String),
}

impl Orientation {
    fn attitude(&self) -> Option<UnitQuaternion<f64>> {
        match self {
            Orientation::Read { nav_from_body, .. } => Some(*nav_from_body),
            _ => None,
        }
    }
}

/// R_b'^l' from NovAtel azimuth, pitch, roll (deg).
pub fn nav_from_novatel(azimuth_deg: f64, pitch_deg: f64, roll_deg: f64) -> UnitQuaternion<f64> {
    let hpr = HeadingPitchRoll::new(
        azimuth_deg.to_radians(),
        pitch_deg.to_radians(),
        roll_deg.to_radians(),
    );
    rotation(hpr.nav_from_body())
}

/// The quaternion of a matrix that is a rotation by construction (closed form, no
/// iteration: input values cannot make it loop).
fn rotation(r: Matrix3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r))
}

fn unix_ns(sec: f64, nsec: f64) -> Option<i64> {
    if !(sec.is_finite() && nsec.is_finite()) || sec.abs() > 1e11 || nsec.abs() > 1e12 {
        return None;
    }
    (sec as i64)
        .checked_mul(1_000_000_000)?
        .checked_add(nsec as i64)
}

fn vec3(v: &[f64]) -> Option<Vector3<f64>> {
    let v = Vector3::new(v[0], v[1], v[2]);
    v.iter().all(|x| x.is_finite()).then_some(v)
}

fn provided(cov0: f64) -> bool {
    cov0 != -1.0
}

fn geodetic(lat_deg: f64, lon_deg: f64, h_m: f64) -> Option<Geodetic> {
    [lat_deg, lon_deg, h_m]
        .iter()
        .all(|x| x.is_finite())
        .then(|| Geodetic::from_deg(lat_deg, lon_deg, h_m))
}

fn nav_sat_fix(v: &[f64]) -> Sample {
    Sample {
        header_unix_ns: unix_ns(v[0], v[1]),
        position: (v[5] >= 0.0).then(|| geodetic(v[2], v[3], v[4])).flatten(),
        ..Default::default()
    }
}

fn imu(v: &[f64]) -> Sample {
    let orientation = if provided(v[6]) {
        orientation_of(v[2], v[3], v[4], v[5])
    } else {
        Orientation::None
    };
    Sample {
        header_unix_ns: unix_ns(v[0], v[1]),
        attitude: orientation.attitude(),
        orientation,
        rates_radps: provided(v[10])
            .then(|| vec3(&v[7..10]).map(|w| flip() * w))
            .flatten(),
        ..Default::default()
    }
}

fn odometry(v: &[f64]) -> Sample {
    let orientation = orientation_of(v[2], v[3], v[4], v[5]);
    Sample {
        header_unix_ns: unix_ns(v[0], v[1]),
        attitude: orientation.attitude(),
        orientation,
        velocity_body_mps: vec3(&v[6..9]).map(|x| flip() * x),
        rates_radps: vec3(&v[9..12]).map(|w| flip() * w),
        ..Default::default()
    }
}

fn twist_enu(v: &[f64]) -> Sample {
    Sample {
        header_unix_ns: unix_ns(v[0], v[1]),
        velocity_ned_mps: vec3(&v[2..5]).map(|x| swap() * x),
        ..Default::default()
    }
}

fn novatel_time(week: f64, ms: f64) -> Option<GpsTime> {
    if !(week.is_finite() && ms.is_finite()) || week <= 0.0 {
        return None;
    }
    GpsTime::from_week_sow(week as i64, ms / 1000.0).ok()
}

/// INSPVA and INSPVAX: lat, lon, h, vn, ve, vu, roll, pitch, azimuth after the times;
/// INSPVA's height is ellipsoidal, INSPVAX's above MSL with the undulation given.
fn novatel_pva(v: &[f64], undulation_m: f64) -> Sample {
    let h = v[6] + undulation_m;
    Sample {
        header_unix_ns: unix_ns(v[0], v[1]),
        gps: novatel_time(v[2], v[3]),
        position: geodetic(v[4], v[5], h),
        velocity_ned_mps: vec3(&[v[7], v[8], -v[9]]),
        attitude: [v[10], v[11], v[12]]
            .iter()
            .all(|x| x.is_finite())
            .then(|| nav_from_novatel(v[12], v[11], v[10])),
        ..Default::default()
    }
}

fn inspva(v: &[f64]) -> Sample {
    novatel_pva(v, 0.0)
}

fn inspvax(v: &[f64]) -> Sample {
    novatel_pva(&v[..13], v[13])
}

fn corrimu(v: &[f64]) -> Sample {
    Sample {
        header_unix_ns: unix_ns(v[0], v[1]),
        gps: novatel_time(v[2], v[3]),
        // pitch about x (right), roll about y (forward), yaw about z (up) → FRD.
        increments_rad: vec3(&[v[5], v[4], -v[6]]),
        ..Default::default()
    }
}

/// u-blox NAV-PVT: GPS time of week iTOW (ms), its week from the message's own UTC date
/// and time (valid date and time flags) via the leap-second table; position and NED
/// velocity only with a 3D or GNSS+DR fix and gnssFixOK. Integers: lat/lon 1e-7 deg,
/// ellipsoidal height mm, velocities mm/s.
fn nav_pvt(v: &[f64]) -> Sample {
    let [itow_ms, year, month, day, hour, min, sec, valid, nano, fix_type, flags, lat, lon, h_mm, vn, ve, vd] =
        v[..17]
    else {
        return Sample::default();
    };
    // Seconds clamped to 59 (a leap second's 60 is within the second before), the
    // signed nanosecond fraction added after.
    let utc = (valid as u32 & 3 == 3)
        .then(|| {
            let date = (
                year as i64,
                u32::try_from(month as i64).ok()?,
                u32::try_from(day as i64).ok()?,
            );
            let (h, m, sec) = (hour as i64, min as i64, (sec as i64).min(59));
            if !((0..24).contains(&h) && (0..60).contains(&m) && (0..60).contains(&sec)) {
                return None;
            }
            let ns_of_day = (h * 3600 + m * 60 + sec) * 1_000_000_000;
            GpsTime::from_calendar(date, ns_of_day, CalendarScale::Utc { offset_s: 0 })
                .ok()?
                .plus_ns(nano as i64)
                .ok()
        })
        .flatten();
    let gps =
        utc.and_then(|u| crate::frames::time::resolve_seconds_of_week(itow_ms / 1000.0, u).ok());
    let fixed = (fix_type == 3.0 || fix_type == 4.0) && flags as u32 & 1 == 1 && gps.is_some();
    Sample {
        gps,
        position: fixed
            .then(|| geodetic(lat * 1e-7, lon * 1e-7, h_mm * 1e-3))
            .flatten(),
        velocity_ned_mps: fixed
            .then(|| vec3(&[vn * 1e-3, ve * 1e-3, vd * 1e-3]))
            .flatten(),
        ..Default::default()
    }
}

fn time_reference(v: &[f64]) -> Sample {
    Sample {
        header_unix_ns: unix_ns(v[0], v[1]),
        own_unix_ns: unix_ns(v[2], v[3]),
        ..Default::default()
    }
}

fn location_fix(v: &[f64]) -> Sample {
    Sample {
        own_unix_ns: unix_ns(v[0], v[1]),
        position: geodetic(v[2], v[3], v[4]),
        velocity_ned_mps: vec3(&v[5..8]).map(|x| swap() * x),
        ..Default::default()
    }
}

fn pose_in_frame(v: &[f64]) -> Sample {
    let orientation = orientation_of(v[2], v[3], v[4], v[5]);
    Sample {
        own_unix_ns: unix_ns(v[0], v[1]),
        attitude: orientation.attitude(),
        orientation,
        ..Default::default()
    }
}

/// Any ROS message that starts with a `std_msgs/Header` (images, camera info): its stamp.
fn stamped(v: &[f64]) -> Sample {
    Sample {
        header_unix_ns: unix_ns(v[0], v[1]),
        ..Default::default()
    }
}

const NOVATEL_HEAD: [&str; 4] = [
    "header.stamp.sec",
    "header.stamp.nanosec",
    "nov_header.gps_week_number",
    "nov_header.gps_week_milliseconds",
];

macro_rules! paths {
    ($($p:expr),* $(,)?) => { &[$($p),*] };
}

/// The table.
pub static KINDS: &[MessageKind] = &[
    MessageKind {
        schema: "sensor_msgs/NavSatFix",
        family: Family::Ros2,
        feeds: &[Field::Position],
        paths: paths!["header.stamp.sec", "header.stamp.nanosec", "latitude", "longitude", "altitude", "status.status"],
        frames: &["header.frame_id"],
        convert: nav_sat_fix,
        note: "NavSatFix: latitude/longitude deg, ellipsoidal altitude; no-fix samples dropped",
    },
    MessageKind {
        schema: "sensor_msgs/Imu",
        family: Family::Ros2,
        feeds: &[Field::Attitude, Field::Rates],
        paths: paths![
            "header.stamp.sec", "header.stamp.nanosec",
            "orientation.x", "orientation.y", "orientation.z", "orientation.w",
            "orientation_covariance[0]",
            "angular_velocity.x", "angular_velocity.y", "angular_velocity.z",
            "angular_velocity_covariance[0]",
        ],
        frames: &["header.frame_id"],
        convert: imu,
        note: "Imu: orientation of FLU in ENU (REP 103) → R_b'^l' = S R(q) D; rates FLU → FRD",
    },
    MessageKind {
        schema: "nav_msgs/Odometry",
        family: Family::Ros2,
        feeds: &[Field::Attitude, Field::Velocity, Field::Rates],
        paths: paths![
            "header.stamp.sec", "header.stamp.nanosec",
            "pose.pose.orientation.x", "pose.pose.orientation.y", "pose.pose.orientation.z", "pose.pose.orientation.w",
            "twist.twist.linear.x", "twist.twist.linear.y", "twist.twist.linear.z",
            "twist.twist.angular.x", "twist.twist.angular.y", "twist.twist.angular.z",
        ],
        frames: &["header.frame_id", "child_frame_id"],
        convert: odometry,
        note: "Odometry: pose orientation taken as FLU in an ENU-aligned world frame (REP 105), twist in the child frame (turned into NED with the trajectory attitude)",
    },
    MessageKind {
        schema: "geometry_msgs/TwistStamped",
        family: Family::Ros2,
        feeds: &[Field::Velocity],
        paths: paths!["header.stamp.sec", "header.stamp.nanosec", "twist.linear.x", "twist.linear.y", "twist.linear.z"],
        frames: &["header.frame_id"],
        convert: twist_enu,
        note: "TwistStamped: linear velocity taken as ENU (x east, y north, z up)",
    },
    MessageKind {
        schema: "geometry_msgs/TwistWithCovarianceStamped",
        family: Family::Ros2,
        feeds: &[Field::Velocity],
        paths: paths!["header.stamp.sec", "header.stamp.nanosec", "twist.twist.linear.x", "twist.twist.linear.y", "twist.twist.linear.z"],
        frames: &["header.frame_id"],
        convert: twist_enu,
        note: "TwistWithCovarianceStamped: linear velocity taken as ENU (x east, y north, z up)",
    },
    MessageKind {
        schema: "novatel_oem7_msgs/INSPVA",
        family: Family::Ros2,
        feeds: &[Field::Position, Field::Velocity, Field::Attitude],
        paths: paths![
            NOVATEL_HEAD[0], NOVATEL_HEAD[1], NOVATEL_HEAD[2], NOVATEL_HEAD[3],
            "latitude", "longitude", "height", "north_velocity", "east_velocity", "up_velocity",
            "roll", "pitch", "azimuth",
        ],
        frames: &["header.frame_id"],
        convert: inspva,
        note: "INSPVA: GNSS time from nov_header (week, ms); ellipsoidal height; azimuth/pitch/roll = heading/pitch/roll",
    },
    MessageKind {
        schema: "novatel_oem7_msgs/INSPVAX",
        family: Family::Ros2,
        feeds: &[Field::Position, Field::Velocity, Field::Attitude],
        paths: paths![
            NOVATEL_HEAD[0], NOVATEL_HEAD[1], NOVATEL_HEAD[2], NOVATEL_HEAD[3],
            "latitude", "longitude", "height", "north_velocity", "east_velocity", "up_velocity",
            "roll", "pitch", "azimuth", "undulation",
        ],
        frames: &["header.frame_id"],
        convert: inspvax,
        note: "INSPVAX: GNSS time from nov_header; ellipsoidal height = height + undulation; azimuth/pitch/roll = heading/pitch/roll",
    },
    MessageKind {
        schema: "novatel_oem7_msgs/CORRIMU",
        family: Family::Ros2,
        feeds: &[Field::Rates],
        paths: paths![
            NOVATEL_HEAD[0], NOVATEL_HEAD[1], NOVATEL_HEAD[2], NOVATEL_HEAD[3],
            "pitch_rate", "roll_rate", "yaw_rate",
        ],
        frames: &["header.frame_id"],
        convert: corrimu,
        note: "CORRIMU: angle increments (RFU) per logging interval → FRD rates; Earth rotation added back",
    },
    MessageKind {
        schema: "ublox_msgs/NavPVT",
        family: Family::Ros2,
        feeds: &[Field::Position, Field::Velocity],
        paths: paths![
            "iTOW", "year", "month", "day", "hour", "min", "sec", "valid", "nano", "fixType",
            "flags", "lat", "lon", "height", "velN", "velE", "velD",
        ],
        frames: &[],
        convert: nav_pvt,
        note: "u-blox NAV-PVT: GPS time of week iTOW (week from the message's UTC date), ellipsoidal height, NED velocity; samples without a 3D fix dropped",
    },
    MessageKind {
        schema: "sensor_msgs/TimeReference",
        family: Family::Ros2,
        feeds: &[],
        paths: paths!["header.stamp.sec", "header.stamp.nanosec", "time_ref.sec", "time_ref.nanosec"],
        frames: &["source"],
        convert: time_reference,
        note: "TimeReference: the event epoch is time_ref (UTC)",
    },
    MessageKind {
        schema: "foxglove.LocationFix",
        family: Family::Json,
        feeds: &[Field::Position, Field::Velocity],
        paths: paths!["timestamp.sec", "timestamp.nsec", "latitude", "longitude", "altitude", "velocity.x", "velocity.y", "velocity.z"],
        frames: &["frame_id"],
        convert: location_fix,
        note: "foxglove.LocationFix (JSON): latitude/longitude deg, altitude m; optional ENU velocity",
    },
    MessageKind {
        schema: "foxglove.LocationFix",
        family: Family::Protobuf,
        feeds: &[Field::Position, Field::Velocity],
        paths: paths!["timestamp.seconds", "timestamp.nanos", "latitude", "longitude", "altitude", "velocity.x", "velocity.y", "velocity.z"],
        frames: &[],
        convert: location_fix,
        note: "foxglove.LocationFix (protobuf): latitude/longitude deg, altitude m; optional ENU velocity",
    },
    MessageKind {
        schema: "foxglove.PoseInFrame",
        family: Family::Json,
        feeds: &[Field::Attitude],
        paths: paths!["timestamp.sec", "timestamp.nsec", "pose.orientation.x", "pose.orientation.y", "pose.orientation.z", "pose.orientation.w"],
        frames: &["frame_id"],
        convert: pose_in_frame,
        note: "foxglove.PoseInFrame (JSON): orientation taken as FLU in an ENU-aligned frame (REP 103)",
    },
    MessageKind {
        schema: "foxglove.PoseInFrame",
        family: Family::Protobuf,
        feeds: &[Field::Attitude],
        paths: paths!["timestamp.seconds", "timestamp.nanos", "pose.orientation.x", "pose.orientation.y", "pose.orientation.z", "pose.orientation.w"],
        frames: &[],
        convert: pose_in_frame,
        note: "foxglove.PoseInFrame (protobuf): orientation taken as FLU in an ENU-aligned frame (REP 103)",
    },
];

/// The stamp-only kind for event topics of any header-carrying ROS message.
pub static STAMPED: MessageKind = MessageKind {
    schema: "*",
    family: Family::Ros2,
    feeds: &[],
    paths: &["header.stamp.sec", "header.stamp.nanosec"],
    frames: &["header.frame_id"],
    convert: stamped,
    note: "events: header.stamp (UTC) of each message",
};

/// The table entry for a schema name and family.
pub fn kind_for(schema_name: &str, family: Family) -> Option<&'static MessageKind> {
    KINDS
        .iter()
        .find(|k| k.schema == schema_name && k.family == family)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::rotation::{r1, r2, r3};
    use crate::io::nav::mcap::write::ros_orientation;

    #[test]
    fn novatel_angles_are_heading_pitch_roll() {
        // NovAtel's own definition, in its vehicle frame RFU starting aligned with ENU
        // (x right = east, y forward = north, z up): azimuth clockwise from north about
        // up, then pitch right-handed about the new x, then roll right-handed about the
        // new y. R_RFU^ENU = R3(−az) R1(pitch) R2(roll).
        for (az, p, r) in [
            (0.0, 0.0, 0.0),
            (30.0, 5.0, -3.0),
            (-135.0, -12.0, 20.0),
            (271.0, 2.5, 44.0),
        ] {
            let (azr, pr, rr) = (f64::to_radians(az), f64::to_radians(p), f64::to_radians(r));
            let rfu_to_enu = r3(-azr) * r1(pr) * r2(rr);
            // FRD coordinates → RFU coordinates: (f, r, d) → (r, f, −d).
            let frd_to_rfu = Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0);
            let expected = swap() * rfu_to_enu * frd_to_rfu;
            let got = nav_from_novatel(az, p, r).to_rotation_matrix().into_inner();
            assert!(
                (got - expected).norm() < 1e-12,
                "{az} {p} {r}: {got} vs {expected}"
            );
        }
    }

    #[test]
    fn ros_quaternions_round_trip_with_the_writer() {
        // Identity: FLU = ENU, a level vehicle heading east.
        let Orientation::Read {
            nav_from_body: q, ..
        } = orientation_of(0.0, 0.0, 0.0, 1.0)
        else {
            panic!("the identity is a unit quaternion")
        };
        let hpr = HeadingPitchRoll::from_nav_from_body(&q.to_rotation_matrix().into_inner());
        assert!((hpr.heading_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!(hpr.pitch_rad.abs() < 1e-12 && hpr.roll_rad.abs() < 1e-12);
        // A pitched, rolled, northwest-heading vehicle through the simulator's writer and back.
        let truth = HeadingPitchRoll::new(-0.8, 0.1, -0.2);
        let w = ros_orientation(&truth);
        let q = orientation_of(w.i, w.j, w.k, w.w).attitude().unwrap();
        let back = HeadingPitchRoll::from_nav_from_body(&q.to_rotation_matrix().into_inner());
        assert!((back.heading_rad - truth.heading_rad).abs() < 1e-12);
        assert!((back.pitch_rad - truth.pitch_rad).abs() < 1e-12);
        assert!((back.roll_rad - truth.roll_rad).abs() < 1e-12);
        // A zero quaternion is no orientation; one off unit length by more than 1 % is
        // refused, one off by less is normalised and its deviation kept.
        assert_eq!(orientation_of(0.0, 0.0, 0.0, 0.0), Orientation::None);
        assert!(matches!(
            orientation_of(0.0, 0.0, 0.0, 1.02),
            Orientation::Refused(_)
        ));
        assert!(matches!(
            orientation_of(0.0, 0.0, f64::NAN, 1.0),
            Orientation::Refused(_)
        ));
        let Orientation::Read {
            nav_from_body,
            deviation,
        } = orientation_of(0.0, 0.0, 0.0, 1.005)
        else {
            panic!("within 1 %")
        };
        assert!((deviation - 0.005).abs() < 1e-12);
        assert!((nav_from_body.into_inner().norm() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn imu_fields_marked_not_provided_give_nothing() {
        let mut v = vec![10.0, 5.0, 0.0, 0.0, 0.0, 1.0, 0.01, 0.1, 0.2, 0.3, 0.0];
        let s = imu(&v);
        assert!(s.attitude.is_some());
        // FLU rate (0.1, 0.2, 0.3) → FRD (0.1, −0.2, −0.3).
        assert_eq!(s.rates_radps, Some(Vector3::new(0.1, -0.2, -0.3)));
        assert_eq!(s.header_unix_ns, Some(10_000_000_005));
        v[6] = -1.0;
        v[10] = -1.0;
        let s = imu(&v);
        assert!(s.attitude.is_none() && s.rates_radps.is_none());
    }

    #[test]
    fn enu_velocities_become_ned_and_no_fix_is_no_position() {
        let s = twist_enu(&[0.0, 0.0, 1.0, 2.0, 3.0]);
        assert_eq!(s.velocity_ned_mps, Some(Vector3::new(2.0, 1.0, -3.0)));
        let fix = nav_sat_fix(&[0.0, 0.0, 45.0, 7.0, 100.0, -1.0]);
        assert!(fix.position.is_none());
        let fix = nav_sat_fix(&[0.0, 0.0, 45.0, 7.0, 100.0, 0.0]);
        assert_eq!(fix.position, Some(Geodetic::from_deg(45.0, 7.0, 100.0)));
    }

    #[test]
    fn novatel_time_and_increments() {
        // INSPVAX: ellipsoidal height = height + undulation; week + ms is the epoch.
        let mut v = vec![
            0.0,
            0.0,
            2134.0,
            506_710_000.0,
            51.0,
            -114.0,
            1000.0,
            1.0,
            2.0,
            3.0,
            0.0,
            0.0,
            90.0,
            -17.0,
        ];
        let s = inspvax(&v);
        assert_eq!(s.position.unwrap().h_m, 983.0);
        assert_eq!(
            s.gps,
            Some(GpsTime::from_week_sow(2134, 506_710.0).unwrap())
        );
        assert_eq!(s.velocity_ned_mps, Some(Vector3::new(1.0, 2.0, -3.0)));
        v.pop();
        assert_eq!(inspva(&v).position.unwrap().h_m, 1000.0);
        // CORRIMU: pitch (x right), roll (y forward), yaw (z up) → FRD (roll, pitch, −yaw).
        let c = corrimu(&[0.0, 0.0, 2134.0, 1000.0, 0.1, 0.2, 0.3]);
        assert_eq!(c.increments_rad, Some(Vector3::new(0.2, 0.1, -0.3)));
    }

    /// Heading, pitch, roll (deg) of a sample's attitude.
    fn hpr_deg(s: &Sample) -> [f64; 3] {
        let a = HeadingPitchRoll::from_nav_from_body(
            &s.attitude.unwrap().to_rotation_matrix().into_inner(),
        );
        [a.heading_rad, a.pitch_rad, a.roll_rad].map(f64::to_degrees)
    }

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-9)
    }

    #[test]
    fn rep_103_imu_cases_worked_by_hand() {
        // Fields: stamp s, ns, orientation x y z w, its covariance[0], rates x y z, their
        // covariance[0]. The body FLU in an ENU world; INS angles of FRD in NED.
        let (s45, c45) = (45f64.to_radians().sin(), 45f64.to_radians().cos());
        // Identity: x forward = east, level.
        let east = imu(&[1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.1, 0.0]);
        assert!(
            close(hpr_deg(&east), [90.0, 0.0, 0.0]),
            "{:?}",
            hpr_deg(&east)
        );
        // A quarter turn left about up (yaw +90° in ENU): facing north, heading 0.
        let north = imu(&[1.0, 0.0, 0.0, 0.0, s45, c45, 0.0, 0.0, 0.0, 0.1, 0.0]);
        assert!(
            close(hpr_deg(&north), [0.0, 0.0, 0.0]),
            "{:?}",
            hpr_deg(&north)
        );
        // Facing east, nose up 10°: a turn of −10° about the left (y) axis.
        let (s5, c5) = (5f64.to_radians().sin(), 5f64.to_radians().cos());
        let up = imu(&[1.0, 0.0, 0.0, -s5, 0.0, c5, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert!(close(hpr_deg(&up), [90.0, 10.0, 0.0]), "{:?}", hpr_deg(&up));
        // Facing east, right wing down 5°: +5° about forward (x) lifts the left side.
        let (s2, c2) = (2.5f64.to_radians().sin(), 2.5f64.to_radians().cos());
        let roll = imu(&[1.0, 0.0, s2, 0.0, 0.0, c2, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert!(
            close(hpr_deg(&roll), [90.0, 0.0, 5.0]),
            "{:?}",
            hpr_deg(&roll)
        );
        // Rates: turning left at 0.1 rad/s about FLU up is −0.1 about FRD down; a rate
        // about left (y) changes sign, about forward (x) not.
        let w = east.rates_radps.unwrap();
        assert!((w - Vector3::new(0.0, 0.0, -0.1)).norm() < 1e-15, "{w}");
        let w = imu(&[1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.2, 0.3, 0.0, 0.0]).rates_radps;
        assert!((w.unwrap() - Vector3::new(0.2, -0.3, 0.0)).norm() < 1e-15);
        // The stamp: 1 s + 5e8 ns.
        let t = imu(&[1.0, 5e8, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(t.header_unix_ns, Some(1_500_000_000));
    }

    #[test]
    fn rep_103_twist_odometry_and_fix_cases_worked_by_hand() {
        // TwistStamped: ENU (3, 4, 1) is NED (4, 3, −1).
        let v = twist_enu(&[0.0, 0.0, 3.0, 4.0, 1.0])
            .velocity_ned_mps
            .unwrap();
        assert!((v - Vector3::new(4.0, 3.0, -1.0)).norm() < 1e-15, "{v}");
        // Odometry: facing north, twist 5 m/s forward and 2 m/s to the left in the body
        // (FLU) frame: FRD (5, −2, 0); yaw rate left 0.1 → FRD −0.1.
        let (s45, c45) = (45f64.to_radians().sin(), 45f64.to_radians().cos());
        let o = odometry(&[0.0, 0.0, 0.0, 0.0, s45, c45, 5.0, 2.0, 0.0, 0.0, 0.0, 0.1]);
        assert!(close(hpr_deg(&o), [0.0, 0.0, 0.0]));
        let vb = o.velocity_body_mps.unwrap();
        assert!((vb - Vector3::new(5.0, -2.0, 0.0)).norm() < 1e-15, "{vb}");
        // In NED through the attitude: 5 north, 2 west.
        let ned = o.attitude.unwrap() * vb;
        assert!((ned - Vector3::new(5.0, -2.0, 0.0)).norm() < 1e-12, "{ned}");
        assert!((o.rates_radps.unwrap() - Vector3::new(0.0, 0.0, -0.1)).norm() < 1e-15);
        // NavSatFix: degrees and the ellipsoidal altitude as given; no fix (−1), nothing.
        let f = nav_sat_fix(&[0.0, 0.0, 45.5, -73.25, 120.0, 0.0]);
        let p = f.position.unwrap();
        assert!((p.lat_rad.to_degrees() - 45.5).abs() < 1e-12);
        assert!((p.lon_rad.to_degrees() + 73.25).abs() < 1e-12);
        assert_eq!(p.h_m, 120.0);
        assert!(nav_sat_fix(&[0.0, 0.0, 45.5, -73.25, 120.0, -1.0])
            .position
            .is_none());
    }
}
