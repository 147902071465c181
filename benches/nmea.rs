//! NMEA core throughput, reported per sentence (`Throughput::Elements`).
//!
//! - `framer_parse`: a realistic mixed epoch (GGA, GSA, 3×GSV, RMC) through `Decoder::push`;
//! - `emit_cycle`: one full output cycle (GGA GLL GSA 3×GSV RMC VTG GST ZDA), per sentence out;
//! - `end_to_end`: bytes → decode → accumulate → `OutputFix` → emit, per input sentence.
//!
//! Target (issue): parse + emit ≤ 2 µs per sentence.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use navgate::nmea::checksum::{hex_pair, xor_checksum};
use navgate::nmea::{
    Decoder, EmitConfig, FixAccumulator, FixKind, GpsFix, NmeaVersion, OutputFix, OutputSigma,
    SentenceSet, Talker,
};
use navgate::time::Timestamp;
use std::hint::black_box;
use std::time::Duration;

const SENTENCES_PER_EPOCH: usize = 6;

fn line(body: &str) -> String {
    let [h, l] = hex_pair(xor_checksum(body.as_bytes()));
    format!("${body}*{}{}\r\n", h as char, l as char)
}

/// One u-blox-like epoch at second `s` of the 12:00 hour: GGA, GSA, 3×GSV, RMC.
fn epoch(s: u32) -> String {
    let t = format!("12{:02}{:02}.00", s / 60 % 60, s % 60);
    let north = 7.038 + f64::from(s) * 1e-4;
    [
        format!("GPGGA,{t},48{north:08.5},N,01131.00000,E,1,08,0.9,545.4,M,46.9,M,,"),
        "GPGSA,A,3,04,05,09,12,24,25,29,31,,,,,1.8,0.9,1.5".to_string(),
        "GPGSV,3,1,11,04,45,123,42,05,30,045,38,09,67,270,45,12,15,310,33".to_string(),
        "GPGSV,3,2,11,24,52,080,44,25,20,200,36,29,71,010,47,31,12,150,30".to_string(),
        "GPGSV,3,3,11,02,05,330,,10,03,100,,26,08,250,".to_string(),
        format!("GPRMC,{t},A,48{north:08.5},N,01131.00000,E,10.5,84.4,140524,,,A"),
    ]
    .iter()
    .map(|b| line(b.as_str()))
    .collect()
}

fn config() -> EmitConfig {
    EmitConfig {
        talker: Talker::GP,
        version: NmeaVersion::V41,
        sentences: SentenceSet {
            gga: true,
            rmc: true,
            vtg: true,
            gsa: true,
            gst: true,
            gll: true,
            zda: true,
            gsv: true,
        },
        compat_estimated: false,
    }
}

fn output_fix(f: &GpsFix) -> OutputFix {
    let kind = if f.valid { FixKind::Gps } else { FixKind::None };
    let sigma = OutputSigma {
        lat_m: 1.8,
        lon_m: 1.3,
        alt_m: Some(3.2),
    };
    OutputFix::from_gps_fix(f, f.utc(), kind, Some(sigma))
}

/// Decodes `bytes`; the completed fixes (the last epoch flushed).
fn decode(bytes: &[u8]) -> Vec<GpsFix> {
    let mut dec = Decoder::new(false);
    let mut acc = FixAccumulator::new();
    let mut fixes = Vec::new();
    let mut n = 0;
    dec.push(bytes, |r| {
        if let Ok(s) = r {
            n += 1;
            acc.push(&s, Timestamp::from_ms(n), &mut fixes);
        }
    });
    fixes.extend(acc.flush());
    fixes
}

fn framer_parse(c: &mut Criterion) {
    let bytes = epoch(0).into_bytes();
    let mut dec = Decoder::new(false);
    let mut g = c.benchmark_group("nmea");
    g.throughput(Throughput::Elements(SENTENCES_PER_EPOCH as u64));
    g.bench_function("framer_parse", |b| {
        b.iter(|| {
            let mut ok = 0usize;
            dec.push(black_box(&bytes), |r| ok += usize::from(r.is_ok()));
            assert_eq!(ok, SENTENCES_PER_EPOCH);
        })
    });
    g.finish();
}

fn emit(c: &mut Criterion) {
    let bytes: String = (0..2).map(epoch).collect();
    let fixes = decode(bytes.as_bytes());
    let fix = &fixes[0];
    let (of, cfg) = (output_fix(fix), config());
    let mut out = Vec::new();
    cfg.emit_cycle(&of, &fix.passthrough, &mut out);
    assert_eq!(out.len(), 10, "GGA GLL GSA 3×GSV RMC VTG GST ZDA: {out:?}");
    let mut g = c.benchmark_group("nmea");
    g.throughput(Throughput::Elements(out.len() as u64));
    g.bench_function("emit_cycle", |b| {
        b.iter(|| {
            out.clear();
            cfg.emit_cycle(black_box(&of), &fix.passthrough, &mut out);
            black_box(&out);
        })
    });
    g.finish();
}

fn end_to_end(c: &mut Criterion) {
    const EPOCHS: u32 = 60;
    let bytes: String = (0..EPOCHS).map(epoch).collect();
    let cfg = config();
    assert_eq!(decode(bytes.as_bytes()).len(), EPOCHS as usize);
    let mut g = c.benchmark_group("nmea");
    g.throughput(Throughput::Elements(
        u64::from(EPOCHS) * SENTENCES_PER_EPOCH as u64,
    ));
    g.bench_function("end_to_end", |b| {
        b.iter_batched_ref(
            || (Decoder::new(false), FixAccumulator::new(), Vec::new()),
            |(dec, acc, out)| {
                let mut fixes = Vec::new();
                let mut n = 0;
                dec.push(black_box(bytes.as_bytes()), |r| {
                    let Ok(s) = r else { return };
                    n += 1;
                    acc.push(&s, Timestamp::from_ms(n), &mut fixes);
                    for f in fixes.drain(..) {
                        cfg.emit_cycle(&output_fix(&f), &f.passthrough, out);
                    }
                });
                black_box(&out);
            },
            BatchSize::SmallInput,
        )
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(50)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    targets = framer_parse, emit, end_to_end
}
criterion_main!(benches);
