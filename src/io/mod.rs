//! I/O at the borders: readers convert to the project's conventions, writers are atomic.
//!
//! One room per concern, so that the reader of a format finds its neighbours:
//! - [`nav`]: trajectory logs — CSV/text with a column map, SBET, MCAP (ROS 2, Foxglove,
//!   NovAtel messages; also the simulator's writer), NMEA, RTKLIB/Emlid solutions, NovAtel
//!   ASCII, logger PHOTO lines, KITTI oxts — and the dispatcher that picks one.
//! - [`events`]: exposure events — CSV, POSPac, InsSynchro, trigger logs, folders of images
//!   named by their time, and the event marks of RTKLIB, NovAtel and MCAP logs.
//! - [`sfm`]: aerial-triangulation / SfM models and EO tables (COLMAP, Bundler, OpenSfM,
//!   MicMac, Metashape, EO CSV) and the import of one into a project.
//! - [`project`]: the project file and its own tables (images, image points, points, EO
//!   observations, the exposure table), ground control in a CRS.
//! - [`ingest`]: one ingestion from files to a file (log + events → exposure table).
//! - Beside them, what every room uses: [`mapped`] (a file's bytes, mapped only when no
//!   one is still writing it), [`text`] (lines, fields, delimiters), [`xml`], [`atomic`]
//!   (outputs written to a temporary file and renamed).

pub mod atomic;
pub mod events;
pub mod ingest;
pub mod mapped;
pub mod nav;
pub mod project;
pub mod sfm;
pub mod sync;
pub mod text;
pub mod xml;
