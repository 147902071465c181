//! Image processing for the SLAM front end. Pure: images in, values out.
//! [`sift`]: SIFT keypoints and descriptors for the high level's fingerprints (Lowe 2004).

pub mod corners;
pub mod image;
pub mod patch;
pub mod search;
pub mod sift;
pub mod stereo_plane;
pub mod stereo_refine;
pub mod track_refine;
pub mod warp;

pub use image::GrayImage;

#[cfg(test)]
pub(crate) mod testutil;
