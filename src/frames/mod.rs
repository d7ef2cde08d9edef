//! The conventions of `docs/CONVENTIONS.md` in one place: time scales ([`time`]), WGS84
//! geodesy and the mapping frame ([`geodesy`]), rotations and Euler conventions
//! ([`rotation`]), and navigation-frame rates and Ṙ ([`navigation`]).
//!
//! Names follow the frames: `nav_from_body` is R_b'^l', `map_from_camera` is R_c^l,
//! `body_from_camera` is the boresight R_c^b, `map_from_nav` is R_l'^l.

pub mod crs;
pub mod geodesy;
pub mod navigation;
pub mod rotation;
pub mod time;

pub use geodesy::{Geodetic, MappingFrame};
pub use rotation::{HeadingPitchRoll, MapFromNavForm, OmegaPhiKappa};
pub use time::GpsTime;
