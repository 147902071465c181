//! Stable names: UUIDv7 route and version ids (RFC 9562: 48-bit Unix milliseconds, version 7,
//! 74 random bits, so ids sort by creation time and two appliances never collide), and the
//! small integer ids that are unique inside one map.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;
use uuid::Uuid;

/// A UUID that is not a version-7 UUID, or text that is not a UUID.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum IdError {
    #[error("`{text}` is not a UUID: {message}")]
    Syntax { text: String, message: String },
    #[error("{id} is a version-{version} UUID, not version 7")]
    NotV7 { id: Uuid, version: usize },
}

fn parse_v7(text: &str) -> Result<Uuid, IdError> {
    let id = Uuid::parse_str(text).map_err(|e| IdError::Syntax {
        text: text.to_string(),
        message: e.to_string(),
    })?;
    match id.get_version_num() {
        7 => Ok(id),
        version => Err(IdError::NotV7 { id, version }),
    }
}

/// `Builder::from_unix_timestamp_millis`: the UUIDv7 of `unix_ms` with the given random bits.
fn v7_from_parts(unix_ms: u64, random: [u8; 10]) -> Uuid {
    uuid::Builder::from_unix_timestamp_millis(unix_ms, &random).into_uuid()
}

/// A route's stable name (the same across all its versions, stores and appliances).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct RouteId(pub Uuid);

/// One saved state of a route's map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct VersionId(pub Uuid);

impl RouteId {
    /// A new id from the clock and the system's random source.
    pub fn generate() -> Self {
        Self(Uuid::now_v7())
    }

    /// The id of `unix_ms` with these random bits (reproducible ids for tests and synthetic
    /// maps).
    pub fn from_parts(unix_ms: u64, random: [u8; 10]) -> Self {
        Self(v7_from_parts(unix_ms, random))
    }

    /// Whether it is a version-7 UUID.
    pub fn is_v7(&self) -> bool {
        self.0.get_version_num() == 7
    }
}

impl VersionId {
    /// A new id from the clock and the system's random source.
    pub fn generate() -> Self {
        Self(Uuid::now_v7())
    }

    /// The id of `unix_ms` with these random bits.
    pub fn from_parts(unix_ms: u64, random: [u8; 10]) -> Self {
        Self(v7_from_parts(unix_ms, random))
    }

    /// Whether it is a version-7 UUID.
    pub fn is_v7(&self) -> bool {
        self.0.get_version_num() == 7
    }
}

impl fmt::Display for RouteId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.hyphenated().fmt(f)
    }
}

impl fmt::Display for VersionId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.hyphenated().fmt(f)
    }
}

impl FromStr for RouteId {
    type Err = IdError;
    fn from_str(s: &str) -> Result<Self, IdError> {
        parse_v7(s).map(Self)
    }
}

impl FromStr for VersionId {
    type Err = IdError;
    fn from_str(s: &str) -> Result<Self, IdError> {
        parse_v7(s).map(Self)
    }
}

/// A high-level node (fingerprint) of the map: stable across the map's versions, so edges,
/// fingerprints, sub-maps and a later refresh refer to it.
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize,
)]
pub struct NodeId(pub u32);

/// A landmark, unique in the whole map (not only in its sub-map).
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize,
)]
pub struct LandmarkId(pub u32);

/// A stretch of the route whose statistics are kept together (what a refresh re-maps).
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize,
)]
pub struct SectionId(pub u32);

/// One appearance of a place (a drive by day, one at night): a node may hold one SIFT
/// fingerprint per experience.
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize,
)]
pub struct ExperienceId(pub u16);

impl fmt::Display for NodeId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "node {}", self.0)
    }
}

impl fmt::Display for LandmarkId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "landmark {}", self.0)
    }
}

impl fmt::Display for SectionId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "section {}", self.0)
    }
}

impl fmt::Display for ExperienceId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "experience {}", self.0)
    }
}
