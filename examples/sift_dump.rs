//! Writes our SIFT features of PNG images as CSV, with timings, for `tools/sift-compare`.
//!
//! `cargo run --release --example sift_dump -- --out DIR [--repeats N] [--upsample [--coarse]]
//!  [--max-features N] IMAGE.png...`
//!
//! For each image `DIR/<stem>.csv`: a header, then one row per feature
//! `x,y,sigma,angle_rad,response,octave,d0..d127`. `DIR/timing.json`: per image the median
//! wall time of `detect_and_describe` over the repeats (ms, this thread only) and the count.
//! Last line on stdout: JSON `{"images":N,"median_ms":M}` (median over the images).

use anyhow::{bail, Context, Result};
use navgate::sensors::dataset::read_gray_png;
use navgate::vision::sift::{detect_and_describe, SiftParams};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

/// CPU time consumed by this thread, in ms.
fn thread_cpu_ms() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, exclusively borrowed `timespec` for the call to fill.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return f64::NAN;
    }
    ts.tv_sec as f64 * 1e3 + ts.tv_nsec as f64 * 1e-6
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

fn main() -> Result<()> {
    let mut out: Option<PathBuf> = None;
    let mut repeats = 5usize;
    let mut params = SiftParams::default();
    let mut images = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--out" => out = Some(args.next().context("--out DIR")?.into()),
            "--repeats" => repeats = args.next().context("--repeats N")?.parse()?,
            "--max-features" => {
                params.max_features = Some(args.next().context("--max-features N")?.parse()?)
            }
            "--upsample" => params.upsample = true,
            "--coarse" => params.coarse_descriptors = true,
            _ if a.starts_with("--") => bail!("unknown option {a}"),
            _ => images.push(PathBuf::from(a)),
        }
    }
    let out = out.context("--out DIR is required")?;
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let mut timing = Vec::new();
    let (mut medians, mut cpu_medians) = (Vec::new(), Vec::new());
    for path in &images {
        let img = read_gray_png(path)?;
        let (mut times, mut cpu) = (Vec::new(), Vec::new());
        let mut feats = Vec::new();
        for _ in 0..repeats.max(1) {
            let (t, c) = (Instant::now(), thread_cpu_ms());
            feats = detect_and_describe(&img, &params);
            cpu.push(thread_cpu_ms() - c);
            times.push(t.elapsed().as_secs_f64() * 1e3);
        }
        let (wall, cpu) = (median(&mut times), median(&mut cpu));
        medians.push(wall);
        cpu_medians.push(cpu);
        let stem = path
            .file_stem()
            .context("image without a file name")?
            .to_string_lossy()
            .into_owned();
        let mut csv = String::from("x,y,sigma,angle_rad,response,octave");
        (0..128).for_each(|k| {
            let _ = write!(csv, ",d{k}");
        });
        csv.push('\n');
        for f in &feats {
            let _ = write!(
                csv,
                "{:.4},{:.4},{:.4},{:.5},{:.6},{}",
                f.px.x, f.px.y, f.scale_px, f.orientation_rad, f.response, f.octave
            );
            f.descriptor.iter().for_each(|d| {
                let _ = write!(csv, ",{d}");
            });
            csv.push('\n');
        }
        let file = out.join(format!("{stem}.csv"));
        std::fs::write(&file, csv).with_context(|| format!("writing {}", file.display()))?;
        timing.push(serde_json::json!({
            "image": stem, "median_ms": wall, "median_cpu_ms": cpu, "features": feats.len(),
            "width": img.width, "height": img.height,
        }));
    }
    std::fs::write(
        out.join("timing.json"),
        serde_json::to_string_pretty(&timing)?,
    )?;
    let (wall, cpu) = (median(&mut medians), median(&mut cpu_medians));
    println!(
        "{}",
        serde_json::json!({"images": images.len(), "median_ms": wall, "median_cpu_ms": cpu})
    );
    Ok(())
}
