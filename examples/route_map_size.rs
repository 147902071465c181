//! The encoded size per km of a synthetic route map (`navgate::maps::synthetic`), whole and
//! by part, and the encode/decode times: the figure in docs/route-maps.md.
//!
//! `cargo run --release --example route_map_size -- [--km K] [--keypoints N]
//!  [--landmarks N] [--turn-every M] [--experiences N] [--seed S] [--real DIR]`
//!
//! `--real DIR` (a stereo dataset folder with `image_l/*.png`, `image_r/*.png`, e.g. the
//! shared KITTI excerpt): the synthetic descriptors are replaced by our SIFT's on those images
//! and the synthetic patches by 11x11 patches of the images at those keypoints (left and
//! right at the same pixel), cycled, so the size is that of real image statistics.
//!
//! Prints one row per part (bytes of a map holding only that part, less the empty map's) and,
//! last, one JSON line `{"km":…,"bytes":…,"kb_per_km":…,…}`.

use anyhow::{bail, Context, Result};
use navgate::maps::codec::{decode, encode};
use navgate::maps::format::{pack_descriptor, QuantPatch, DESCRIPTOR_BYTES, DESCRIPTOR_LEN};
use navgate::maps::synthetic::{route_map, SynthParams};
use navgate::maps::RouteMap;
use navgate::sensors::dataset::read_gray_png;
use navgate::vision::patch::Patch;
use navgate::vision::sift::{detect_and_describe, SiftParams};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Real descriptors, and real (left, right) patch pairs.
type RealContent = (Vec<[u8; DESCRIPTOR_LEN]>, Vec<[QuantPatch; 2]>);

/// Our SIFT's descriptors of the left images and the quantised (left, right) patches at their
/// keypoints.
fn real_content(dir: &Path, patch_size: u32) -> Result<RealContent> {
    let mut names: Vec<PathBuf> = std::fs::read_dir(dir.join("image_l"))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "png"))
        .collect();
    names.sort();
    let (mut descriptors, mut patches) = (Vec::new(), Vec::new());
    for left_path in &names {
        let left = read_gray_png(left_path)?;
        let right_path = dir
            .join("image_r")
            .join(left_path.file_name().context("name")?);
        let right = read_gray_png(&right_path)?;
        for f in detect_and_describe(&left.stretched(0.01, 0.99), &SiftParams::default()) {
            descriptors.push(f.descriptor);
            let (x, y) = (f.px.x.round() as i32, f.px.y.round() as i32);
            let l = Patch::extract(&left, x, y, patch_size);
            let r = Patch::extract(&right, x, y, patch_size);
            if let (Some(l), Some(r)) = (l, r) {
                patches.push([QuantPatch::from_patch(&l)?, QuantPatch::from_patch(&r)?]);
            }
        }
    }
    if descriptors.is_empty() || patches.is_empty() {
        bail!("{}: no SIFT features in image_l/*.png", dir.display());
    }
    Ok((descriptors, patches))
}

/// `map` with its descriptors and patches replaced by `real`'s, cycled.
fn with_real(map: &mut RouteMap, real: &RealContent) {
    let mut d = real.0.iter().cycle();
    for f in &mut map.fingerprints {
        for chunk in f.descriptors.chunks_mut(DESCRIPTOR_BYTES) {
            chunk.copy_from_slice(&pack_descriptor(d.next().expect("cycled")));
        }
    }
    let mut p = real.1.iter().cycle();
    for l in map.submaps.iter_mut().flat_map(|s| &mut s.landmarks) {
        l.patches = p.next().expect("cycled").to_vec();
    }
}

fn bytes_of(map: &RouteMap) -> Result<usize> {
    Ok(encode(map)?.bytes.len())
}

fn main() -> Result<()> {
    let mut p = SynthParams::default();
    let mut km = 10.0;
    let mut real: Option<PathBuf> = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().with_context(|| format!("{a} needs a value"));
        match a.as_str() {
            "--km" => km = value()?.parse()?,
            "--keypoints" => p.keypoints = value()?.parse()?,
            "--landmarks" => p.landmarks_per_submap = value()?.parse()?,
            "--turn-every" => p.turn_every_m = value()?.parse()?,
            "--experiences" => p.experiences = value()?.parse()?,
            "--seed" => p.seed = value()?.parse()?,
            "--real" => real = Some(PathBuf::from(value()?)),
            other => bail!("unknown argument {other}"),
        }
    }
    p.length_m = km * 1000.0;
    let mut map = route_map(&p);
    if let Some(dir) = &real {
        let content = real_content(dir, p.patch_size)?;
        println!(
            "real content from {}: {} descriptors, {} patch pairs",
            dir.display(),
            content.0.len(),
            content.1.len()
        );
        with_real(&mut map, &content);
    }
    let t = Instant::now();
    let encoded = encode(&map)?;
    let encode_ms = t.elapsed().as_secs_f64() * 1e3;
    let t = Instant::now();
    decode(&encoded.bytes)?;
    let decode_ms = t.elapsed().as_secs_f64() * 1e3;
    let raw = postcard::to_stdvec(&map)?.len();

    let mut graph_only = map.clone();
    graph_only.fingerprints.clear();
    graph_only.submaps.clear();
    let mut no_prints = map.clone();
    no_prints.fingerprints.clear();
    let mut no_landmarks = map.clone();
    no_landmarks.submaps.clear();
    let total = encoded.bytes.len();
    let graph = bytes_of(&graph_only)?;
    let prints = total - bytes_of(&no_prints)?;
    let landmarks = total - bytes_of(&no_landmarks)?;
    let s = map.summary();
    let per_km = |b: usize| b as f64 / 1024.0 / km;
    println!(
        "{km} km: {} nodes, {} edges, {} fingerprints ({} keypoints), {} landmarks",
        s.nodes, s.edges, s.fingerprints, s.keypoints, s.landmarks
    );
    println!("| part | bytes | KB/km |\n|---|---|---|");
    for (part, b) in [
        ("graph (nodes, edges, sections, header)", graph),
        ("SIFT fingerprints", prints),
        ("landmarks", landmarks),
        ("whole map", total),
    ] {
        println!("| {part} | {b} | {:.1} |", per_km(b));
    }
    println!(
        "raw postcard {raw} bytes ({:.1} KB/km); encode {encode_ms:.1} ms, decode+validate {decode_ms:.1} ms",
        per_km(raw)
    );
    println!(
        "{}",
        serde_json::json!({
            "km": km,
            "bytes": total,
            "kb_per_km": per_km(total),
            "graph_kb_per_km": per_km(graph),
            "fingerprints_kb_per_km": per_km(prints),
            "landmarks_kb_per_km": per_km(landmarks),
            "raw_kb_per_km": per_km(raw),
            "encode_ms": encode_ms,
            "decode_ms": decode_ms,
            "keypoints_per_fingerprint": p.keypoints,
            "landmarks_per_submap": p.landmarks_per_submap,
            "turn_every_m": p.turn_every_m,
            "real": real.map(|d| d.display().to_string()),
        })
    );
    Ok(())
}
