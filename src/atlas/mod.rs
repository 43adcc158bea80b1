//! Texture atlases: charts laid out on one page. So far: the packer ([`pack`]); chart
//! segmentation and cutting to a disk build on it.

pub mod charts;
pub mod pack;
