//! Reading MCAP logs (ROS 2, NovAtel and Foxglove messages) as trajectories and events.
//!
//! - [`container`]: the MCAP records, chunks and summary; indexed or streaming reading,
//!   errors at byte offsets, truncated files.
//! - [`bounds`]: every declared length checked before it is parsed or allocated.
//! - [`ros2msg`]: `ros2msg` schema text and a CDR decoder compiled from it.
//! - [`protobuf`]: protobuf decoding from the schema's FileDescriptorSet.
//! - [`decode`]: one interface over CDR, protobuf and JSON.
//! - [`messages`]: the table of message types, their field paths and conventions.
//! - [`assemble`]: topics → one trajectory (sources, epochs, time scales), events, listing.

pub mod assemble;
pub mod bounds;
pub mod container;
pub mod decode;
pub mod frames;
pub mod messages;
pub mod protobuf;
pub mod ros2msg;
pub mod write;

pub use assemble::{
    list_topics, read_events, read_frames, read_trajectory, McapOptions, Stamp, TopicInfo,
};
