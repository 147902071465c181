use super::*;
use crate::maps::format::{ExperienceId, Landmark, LandmarkId, NodeId, Origin, Submap};
use crate::maps::synthetic::{route_map, SynthParams};
use proptest::prelude::*;

fn small(seed: u64) -> RouteMap {
    route_map(&SynthParams {
        length_m: 80.0,
        turn_every_m: 30.0,
        keypoints: 4,
        landmarks_per_submap: 2,
        seed,
        ..SynthParams::default()
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// encode → decode gives the same map back, and encoding is deterministic (the store's
    /// content hash names the content).
    #[test]
    fn encode_decode_round_trip(
        seed in any::<u64>(),
        length_m in 0.0f64..300.0,
        keypoints in 0usize..6,
        landmarks in 0usize..4,
        experiences in 1u16..4,
        anchored in 0.0f64..=1.0,
        name in "[a-z0-9][a-z0-9._-]{0,20}",
        no_origin in any::<bool>(),
        extra in proptest::collection::vec((any::<f32>(), any::<u8>()), 0..4),
    ) {
        let mut m = route_map(&SynthParams {
            name,
            length_m,
            turn_every_m: 20.0,
            keypoints,
            experiences,
            landmarks_per_submap: landmarks,
            anchored_fraction: anchored,
            seed,
            ..SynthParams::default()
        });
        if no_origin {
            m.origin = None;
        }
        // Landmarks without the optional parts, at finite positions from the strategy.
        let landmarks: Vec<Landmark> = extra
            .iter()
            .enumerate()
            .filter(|(_, (x, _))| x.is_finite())
            .map(|(k, &(x, b))| Landmark {
                id: LandmarkId(1_000_000 + k as u32),
                position_m: [x, f32::from(b), -x],
                covariance: None,
                patches: Vec::new(),
                init_pose: None,
            })
            .collect();
        m.submaps.retain(|s| s.node != NodeId(0));
        m.submaps.push(Submap { node: NodeId(0), landmarks });
        let e = encode(&m).expect("valid");
        let (back, hash) = decode(&e.bytes).expect("decodes");
        prop_assert_eq!(&back, &m);
        prop_assert_eq!(hash, e.sha256);
        prop_assert_eq!(encode(&back).expect("valid").bytes, e.bytes);
    }
}

#[test]
fn every_truncation_is_refused_as_truncated() {
    let e = encode(&small(1)).expect("valid");
    let n = e.bytes.len();
    for len in [0, 1, 7, 8, 59, 60, 61, n / 2, n - 1] {
        let err = decode(&e.bytes[..len]).expect_err("truncated");
        assert!(err.to_string().contains("truncated"), "{len}: {err}");
    }
    let mut longer = e.bytes.clone();
    longer.push(0);
    assert_eq!(decode(&longer), Err(CodecError::Trailing { extra: 1 }));
}

#[test]
fn a_flipped_bit_anywhere_is_refused() {
    let e = encode(&small(2)).expect("valid");
    for at in (0..e.bytes.len()).step_by(97) {
        let mut b = e.bytes.clone();
        b[at] ^= 0x10;
        let err = decode(&b).expect_err("corrupted");
        let expected = match at {
            0..=7 => "not a navgate route map",
            8..=9 => "format version",
            10..=11 => "compression",
            12..=19 => "payload bytes",
            20..=27 => "inflates to",
            _ => "content hash mismatch",
        };
        // A flipped length may also announce more than there is ("truncated") or less
        // ("bytes after"); a flipped raw length above the cap is "larger".
        let text = err.to_string();
        let ok = text.contains(expected)
            || (12..=19).contains(&at) && (text.contains("truncated") || text.contains("after"))
            || (20..=27).contains(&at) && text.contains("larger");
        assert!(ok, "byte {at}: {text}");
    }
}

#[test]
fn foreign_files_and_other_versions_are_refused_by_name() {
    let err = decode(b"SQLite format 3\0 and then a good deal more bytes than a header's sixty")
        .expect_err("foreign");
    assert!(matches!(err, CodecError::Magic { .. }), "{err}");
    assert!(err.to_string().contains("\"SQLite f\""), "{err}");
    let mut b = encode(&small(3)).expect("valid").bytes;
    b[8..10].copy_from_slice(&(FORMAT_VERSION + 1).to_le_bytes());
    assert_eq!(
        decode(&b),
        Err(CodecError::Version {
            found: FORMAT_VERSION + 1,
            supported: FORMAT_VERSION
        })
    );
}

#[test]
fn a_well_framed_payload_is_still_checked() {
    // Valid postcard, invalid map: a fingerprint of a node that is not there.
    let mut m = small(4);
    m.fingerprints[0].node = NodeId(999);
    let raw = postcard::to_stdvec(&m).expect("serialises");
    let err = decode(&frame(&raw).expect("frames").bytes).expect_err("invalid");
    assert!(
        matches!(
            err,
            CodecError::Invalid(ValidateError::UnknownNode {
                node: NodeId(999),
                ..
            })
        ),
        "{err}"
    );
    // Not a map at all, and a map with a byte left over.
    let err = decode(&frame(b"\x01\x02\x03").expect("frames").bytes).expect_err("garbage");
    assert!(matches!(err, CodecError::Payload(_)), "{err}");
    let mut raw = postcard::to_stdvec(&small(5)).expect("serialises");
    raw.push(0);
    let err = decode(&frame(&raw).expect("frames").bytes).expect_err("trailing");
    assert!(err.to_string().contains("1 bytes left"), "{err}");
    // encode refuses an invalid map.
    let mut m = small(6);
    m.fingerprints[0].experience = ExperienceId(0);
    m.fingerprints.push(m.fingerprints[0].clone());
    assert!(matches!(encode(&m), Err(CodecError::Invalid(_))));
    let mut m = small(7);
    m.origin = Some(Origin {
        lat_deg: 0.0,
        lon_deg: 200.0,
        h_m: 0.0,
    });
    assert!(matches!(
        encode(&m),
        Err(CodecError::Invalid(ValidateError::Origin(_)))
    ));
}
