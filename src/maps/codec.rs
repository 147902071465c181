//! A route map's file (what the store keeps as a version's blob and `navgate maps export`
//! writes, byte for byte):
//!
//! | offset | bytes | field |
//! |---|---|---|
//! | 0 | 8 | magic `NGMAP\r\n\x1a` (a text-mode transfer or a foreign file fails here) |
//! | 8 | 2 | format version, little-endian ([`FORMAT_VERSION`]) |
//! | 10 | 2 | compression: 1 = raw deflate (RFC 1951) |
//! | 12 | 8 | payload bytes (compressed), little-endian |
//! | 20 | 8 | raw bytes (the `postcard` encoding, inflated), at most [`MAX_RAW_BYTES`] |
//! | 28 | 32 | SHA-256 of the payload: the version's content hash |
//! | 60 | … | payload: deflate(`postcard(RouteMap)`) |
//!
//! Reading checks, in this order, each refusal naming the problem: magic, length, version,
//! compression, payload length (truncation, trailing bytes), hash (corruption; checked before
//! inflating, so a corrupted file never reaches the inflater or the deserialiser), inflated
//! length, the `postcard` structure (all bytes consumed), then [`RouteMap::validate`].
//! `postcard` is serde's compact binary form: varint integers, no field names, so the
//! structs' field order is the format and [`FORMAT_VERSION`] must change with it.

use super::format::{RouteMap, FORMAT_VERSION};
use super::validate::ValidateError;
use sha2::{Digest, Sha256};
use std::io::{Read, Write};

pub const MAGIC: [u8; 8] = *b"NGMAP\r\n\x1a";
pub const HEADER_LEN: usize = 60;
/// Compression code of raw deflate.
pub const DEFLATE: u16 = 1;
/// Largest inflated payload accepted (a 10 km map is ~2 MB).
pub const MAX_RAW_BYTES: u64 = 256 << 20;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CodecError {
    #[error("truncated: {len} bytes, a route map file has at least {HEADER_LEN}")]
    TooShort { len: usize },
    #[error("not a navgate route map (its first bytes are {found}, a map's are {expected})")]
    Magic { found: String, expected: String },
    #[error("format version {found} is not supported (this navgate reads version {supported})")]
    Version { found: u16, supported: u16 },
    #[error("unknown compression {0} (1 = deflate)")]
    Compression(u16),
    #[error("truncated: the header announces {expected} payload bytes, the file has {got}")]
    Truncated { expected: u64, got: u64 },
    #[error("{extra} bytes after the payload: not one map file")]
    Trailing { extra: u64 },
    #[error("content hash mismatch (corrupted): header {expected}, payload {got}")]
    Hash { expected: String, got: String },
    #[error("raw payload of {raw} bytes is larger than the {MAX_RAW_BYTES} allowed")]
    TooLarge { raw: u64 },
    #[error("payload does not inflate: {0}")]
    Inflate(String),
    #[error("payload inflates to {got} bytes, the header says {expected}")]
    RawLength { expected: u64, got: u64 },
    #[error("payload is not a route map: {0}")]
    Payload(String),
    #[error("invalid map: {0}")]
    Invalid(ValidateError),
    #[error("cannot encode: {0}")]
    Encode(String),
}

impl From<ValidateError> for CodecError {
    fn from(e: ValidateError) -> Self {
        CodecError::Invalid(e)
    }
}

/// A map's file and its content hash.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Encoded {
    pub bytes: Vec<u8>,
    pub sha256: [u8; 32],
}

impl Encoded {
    pub fn sha256_hex(&self) -> String {
        hex(&self.sha256)
    }
}

/// Lower-case hexadecimal.
pub fn hex(bytes: &[u8]) -> String {
    use std::fmt::Write as _;
    bytes
        .iter()
        .fold(String::with_capacity(bytes.len() * 2), |mut s, b| {
            let _ = write!(s, "{b:02x}");
            s
        })
}

/// SHA-256.
pub fn sha256(bytes: &[u8]) -> [u8; 32] {
    Sha256::digest(bytes).into()
}

/// The file of a valid map (an invalid one is refused: a store never holds one).
pub fn encode(map: &RouteMap) -> Result<Encoded, CodecError> {
    map.validate()?;
    let raw = postcard::to_stdvec(map).map_err(|e| CodecError::Encode(e.to_string()))?;
    frame(&raw)
}

/// Compresses `raw` (a `postcard` payload) and puts the header in front; for [`encode`], and
/// for tests and the fuzz target that need a well-framed file around any payload.
pub fn frame(raw: &[u8]) -> Result<Encoded, CodecError> {
    if raw.len() as u64 > MAX_RAW_BYTES {
        return Err(CodecError::TooLarge {
            raw: raw.len() as u64,
        });
    }
    let mut z = flate2::write::DeflateEncoder::new(Vec::new(), flate2::Compression::best());
    z.write_all(raw)
        .map_err(|e| CodecError::Encode(e.to_string()))?;
    let payload = z.finish().map_err(|e| CodecError::Encode(e.to_string()))?;
    let hash = sha256(&payload);
    let mut bytes = Vec::with_capacity(HEADER_LEN + payload.len());
    bytes.extend_from_slice(&MAGIC);
    bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    bytes.extend_from_slice(&DEFLATE.to_le_bytes());
    bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&(raw.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&hash);
    bytes.extend_from_slice(&payload);
    Ok(Encoded {
        bytes,
        sha256: hash,
    })
}

/// What the header says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Header {
    pub format_version: u16,
    pub payload_len: u64,
    pub raw_len: u64,
    pub sha256: [u8; 32],
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&b[at..at + 8]);
    u64::from_le_bytes(a)
}

/// Checks the header and that the payload is all there and hashes to it.
pub fn read_header(bytes: &[u8]) -> Result<Header, CodecError> {
    // A short file that does not even start as a map is foreign, not truncated.
    let start = bytes.len().min(MAGIC.len());
    if bytes[..start] != MAGIC[..start] {
        return Err(CodecError::Magic {
            found: format!("{:?}", String::from_utf8_lossy(&bytes[..start])),
            expected: format!("{:?}", String::from_utf8_lossy(&MAGIC)),
        });
    }
    if bytes.len() < HEADER_LEN {
        return Err(CodecError::TooShort { len: bytes.len() });
    }
    let format_version = u16::from_le_bytes([bytes[8], bytes[9]]);
    if format_version != FORMAT_VERSION {
        return Err(CodecError::Version {
            found: format_version,
            supported: FORMAT_VERSION,
        });
    }
    let compression = u16::from_le_bytes([bytes[10], bytes[11]]);
    if compression != DEFLATE {
        return Err(CodecError::Compression(compression));
    }
    let payload_len = u64_at(bytes, 12);
    let raw_len = u64_at(bytes, 20);
    let mut sha = [0u8; 32];
    sha.copy_from_slice(&bytes[28..60]);
    let got = (bytes.len() - HEADER_LEN) as u64;
    if got < payload_len {
        return Err(CodecError::Truncated {
            expected: payload_len,
            got,
        });
    }
    if got > payload_len {
        return Err(CodecError::Trailing {
            extra: got - payload_len,
        });
    }
    let actual = sha256(&bytes[HEADER_LEN..]);
    if actual != sha {
        return Err(CodecError::Hash {
            expected: hex(&sha),
            got: hex(&actual),
        });
    }
    if raw_len > MAX_RAW_BYTES {
        return Err(CodecError::TooLarge { raw: raw_len });
    }
    Ok(Header {
        format_version,
        payload_len,
        raw_len,
        sha256: sha,
    })
}

/// A map file → the valid map and its content hash (module doc for the checks).
pub fn decode(bytes: &[u8]) -> Result<(RouteMap, [u8; 32]), CodecError> {
    let header = read_header(bytes)?;
    let mut raw = Vec::new();
    flate2::read::DeflateDecoder::new(&bytes[HEADER_LEN..])
        .take(header.raw_len + 1)
        .read_to_end(&mut raw)
        .map_err(|e| CodecError::Inflate(e.to_string()))?;
    if raw.len() as u64 != header.raw_len {
        return Err(CodecError::RawLength {
            expected: header.raw_len,
            got: raw.len() as u64,
        });
    }
    Ok((decode_payload(&raw)?, header.sha256))
}

/// A `postcard` payload → the valid map; every byte must belong to it.
pub fn decode_payload(raw: &[u8]) -> Result<RouteMap, CodecError> {
    let (map, rest): (RouteMap, &[u8]) =
        postcard::take_from_bytes(raw).map_err(|e| CodecError::Payload(e.to_string()))?;
    if !rest.is_empty() {
        return Err(CodecError::Payload(format!(
            "{} bytes left after the map",
            rest.len()
        )));
    }
    map.validate()?;
    Ok(map)
}

#[cfg(test)]
mod tests;
