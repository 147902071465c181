//! The simulator's pure core: a textured city, a route, a stereo camera and a GPS receiver with
//! realistic errors. No I/O: the dataset writer lives at the edge.
//!
//! World frame: ENU metres at the scenario's geodetic origin (x east, y north, z up). Camera
//! frames: x right, y down, z forward (as in [`crate::camera`]); the vehicle frame is the left
//! camera's (thesis §4.2).

pub mod buildings;
pub mod city;
pub mod gps_model;
pub mod grid;
pub mod lighting;
pub mod path;
pub mod render;
pub mod route;
pub mod scenario;
pub mod scene;
pub mod sky;
pub mod texture;
pub mod traffic;
pub mod truth;
pub mod world;
