//! An exposure event: which image was taken when — its *recorded* time tag, as the events
//! file gives it (read at the border, [`crate::io::events`]).

use crate::frames::time::resolve_seconds_of_week;
use crate::frames::GpsTime;

/// An event's time as the file gives it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EventTime {
    Gps(GpsTime),
    /// GPS seconds of week, week unknown.
    SecondsOfWeek(f64),
}

/// One exposure event.
#[derive(Clone, Debug, PartialEq)]
pub struct ExposureEvent {
    pub id: String,
    pub time: EventTime,
    /// 1-based line in the events file.
    pub line: usize,
    /// The offset from the logged (antenna) position to the camera at this exposure, in the
    /// local navigation frame (north, east, down; m), where the events file gives one (DJI
    /// `Timestamp.MRK`): added to the interpolated position before anything else.
    pub camera_offset_ned_m: Option<[f64; 3]>,
}

impl ExposureEvent {
    /// The event's GPS epoch, resolving seconds of week against a reference epoch.
    pub fn epoch(
        &self,
        reference: GpsTime,
    ) -> std::result::Result<GpsTime, crate::frames::time::TimeError> {
        match self.time {
            EventTime::Gps(t) => Ok(t),
            EventTime::SecondsOfWeek(sow) => resolve_seconds_of_week(sow, reference),
        }
    }
}
