//! Aerial-triangulation and SfM results and EO tables, read into one model of cameras,
//! images, points and tracks ([`model::Model`]), and the import of such a model into a
//! project ([`import`]).

pub mod bundler;
pub mod colmap;
pub mod eo_table;
pub mod import;
pub mod metashape;
pub mod micmac;
pub mod model;
pub mod opensfm;
pub mod sequence;
