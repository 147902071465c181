//! Image processing for the SLAM front end. Pure: images in, values out.

pub mod corners;
pub mod image;

pub use image::GrayImage;
