//! Route maps for recurrent routes (issue 19, step 10): the stored form of a learnt route, its
//! file encoding and the SQLite store of its versions. Pure except [`store`].
//!
//! # Layout
//! - [`format`](mod@format): the plain serde structs of a [`RouteMap`] (high-level nodes with world poses,
//!   covariances and GPS anchors; edges; SIFT fingerprints with quantised descriptors and 3D
//!   points, one set per *experience*; sub-maps' landmarks with quantised patches; per-section
//!   statistics; the tangent-plane origin and the rig), separate from the live filter state,
//!   with stable ids and [`FORMAT_VERSION`].
//! - [`validate`](mod@validate): every count, reference and number of a map checked
//!   ([`RouteMap::validate`]), the error naming the problem.
//! - [`codec`]: the file: magic, format version, deflated `postcard` payload, its SHA-256
//!   ([`encode`], [`decode`]); what `navgate maps export` writes and `import` reads.
//! - [`convert`]: a map from the live high level ([`RouteMap::from_highlevel`]).
//! - [`localise`]: a stored map as the relocaliser's places and prints
//!   ([`RouteMap::localiser`]).
//! - [`refresh`]: a stored route refreshed by a drive on it (sections that no longer match,
//!   experiences, new places).
//! - [`synthetic`]: seeded synthetic route maps of a given length (size measurement, tests,
//!   the crash test's child).
//! - [`store`]: the SQLite store (WAL, `user_version` migrations, one transaction per save,
//!   the last N versions per route, head pointers for rollback). The one I/O part.
//!
//! docs/route-maps.md has the format's tables, the store's schema, the size per km and why.

pub mod codec;
pub mod convert;
pub mod format;
pub mod localise;
pub mod refresh;
pub mod store;
pub mod synthetic;
pub mod validate;

pub use codec::{decode, encode, CodecError, Encoded};
pub use format::{
    Edge, EdgeKind, ExperienceId, GpsAnchor, Landmark, LandmarkCovariance, LandmarkId, MapPose,
    Node, NodeId, Origin, PoseCovariance, QuantPatch, RouteId, RouteMap, SectionId, SectionStats,
    SiftFingerprint, SiftKeypoint, Submap, VersionId, FORMAT_VERSION,
};
pub use store::{Store, StoreError};
pub use validate::ValidateError;
