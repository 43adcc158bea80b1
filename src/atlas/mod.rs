//! Texture atlases: segmentation into charts ([`charts`]), the chart and its validity test
//! ([`chart`]), splitting (`split`) and merging (`merge`) of charts, the pipeline that
//! cuts, flattens, splits and packs them ([`build`]), its progress callback ([`progress`]), and
//! the packer ([`pack`]).
//!
//! Imports nothing itself; re-exports the public face of [`build`]. Inside `atlas`, `build` imports
//! the other files and none of them imports `build`; `chart` imports only `charts` and `pack`;
//! `charts`, `pack`, `progress` and `quality` import nothing of `atlas`.

pub mod build;
pub mod chart;
pub mod charts;
mod flatten;
mod merge;
pub mod pack;
pub mod progress;
pub mod quality;
mod split;

pub use build::{
    Atlas, AtlasOptions, AtlasProgress, ChartInfo, ChartMethod, Stage, atlas, atlas_with,
};
