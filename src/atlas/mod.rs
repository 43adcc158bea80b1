//! Texture atlases: charts ([`charts`]), the pipeline that cuts, flattens and splits them
//! ([`build`]), and the packer ([`pack`]).

pub mod build;
pub mod charts;
mod merge;
pub mod pack;
pub mod quality;

pub use build::{Atlas, AtlasOptions, ChartInfo, ChartMethod, atlas};
