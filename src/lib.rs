#![warn(clippy::unwrap_used)]
pub mod geo;
pub mod nmea;
pub mod time;
