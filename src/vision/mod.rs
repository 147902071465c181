//! Image processing for the SLAM front end. Pure: images in, values out.

pub mod corners;
pub mod image;
pub mod patch;
pub mod search;
pub mod stereo_plane;
pub mod stereo_refine;
pub mod track_refine;
pub mod warp;

pub use image::GrayImage;

#[cfg(test)]
pub(crate) mod testutil;
