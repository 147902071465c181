//! Arbitrary bytes → the route map import path (`navgate maps import`, `Store::import`).
//!
//! The bytes are tried twice: as a map file (`codec::decode`: magic, version, lengths, SHA-256,
//! inflate, `postcard`, `validate`), and, because random bytes seldom get past the hash, as a
//! payload framed with a correct header (`codec::frame` then `decode`: the `postcard` reader and
//! every check of `validate` on arbitrary structures).
//!
//! Invariants, not just "no panic":
//! - whatever decodes is valid, its hash is the SHA-256 of the file's payload, and it encodes
//!   to a file that decodes to the same map with the same bytes again;
//! - a refused file is refused the same way every time (the same error a second time).
#![no_main]

use libfuzzer_sys::fuzz_target;
use navgate::maps::codec::{decode, encode, frame, sha256, HEADER_LEN};

fn check(file: &[u8]) {
    match decode(file) {
        Ok((map, hash)) => {
            assert_eq!(hash, sha256(&file[HEADER_LEN..]));
            map.validate().expect("a decoded map is valid");
            let again = encode(&map).expect("a decoded map encodes");
            let (back, back_hash) = decode(&again.bytes).expect("our own file decodes");
            assert_eq!(back, map);
            assert_eq!(back_hash, again.sha256);
            assert_eq!(encode(&back).expect("encodes").bytes, again.bytes);
        }
        // As text: an error may carry a NaN, which is not equal to itself.
        Err(e) => assert_eq!(
            decode(file).err().map(|e| e.to_string()),
            Some(e.to_string())
        ),
    }
}

fuzz_target!(|data: &[u8]| {
    check(data);
    if let Ok(framed) = frame(data) {
        check(&framed.bytes);
    }
});
