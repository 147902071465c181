//! Sentence in → corrected sentence out through ptys, end to end through the real pipeline
//! (reader thread, core thread, writer thread, kernel ptys on both sides).
//!
//! A 10 Hz receiver epoch (GGA + RMC) is written into the GPS pty; the latency of an epoch is
//! from the moment its last byte was written to the moment our GGA for it has been read in full
//! from the navigator pty. `cargo bench --bench pty_latency [-- --epochs N]`; prints the
//! distribution and, last, one JSON line.

use navgate::config::Config;
use navgate::outputs::OutputTarget;
use navgate::pipeline::{self, PipelineIo};
use nix::pty::openpty;
use std::io::{Read, Write};
use std::os::fd::AsRawFd;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

fn with_cs(body: &str) -> String {
    let cs = body.bytes().fold(0u8, |a, b| a ^ b);
    format!("${body}*{cs:02X}\r\n")
}

fn epoch(i: u32) -> (String, String) {
    let (s, ds) = (i / 10, i % 10);
    let tod = format!(
        "{:02}{:02}{:02}.{}0",
        12 + s / 3600,
        (s / 60) % 60,
        s % 60,
        ds
    );
    let lat_min = 7.038 + f64::from(i) * 1e-4;
    (
        format!(
            "{:02}{:02}{:02}.{}0",
            12 + s / 3600,
            (s / 60) % 60,
            s % 60,
            ds
        ),
        with_cs(&format!(
            "GPGGA,{tod},48{lat_min:08.5},N,01131.00000,E,1,08,0.9,545.4,M,46.9,M,,"
        )) + &with_cs(&format!(
            "GPRMC,{tod},A,48{lat_min:08.5},N,01131.00000,E,10.0,84.4,140524,,,A"
        )),
    )
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    let i = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

fn main() {
    let epochs: u32 = std::env::args()
        .skip_while(|a| a != "--epochs")
        .nth(1)
        .and_then(|v| v.parse().ok())
        .unwrap_or(400);
    let gps = openpty(None, None).expect("gps pty");
    let out = openpty(None, None).expect("out pty");
    let gps_path =
        std::fs::read_link(format!("/proc/self/fd/{}", gps.slave.as_raw_fd())).expect("gps path");
    let out_path =
        std::fs::read_link(format!("/proc/self/fd/{}", out.slave.as_raw_fd())).expect("out path");
    // Raw on both slaves, as a serial port would be.
    for fd in [&gps.slave, &out.slave] {
        let mut t = nix::sys::termios::tcgetattr(fd).expect("tcgetattr");
        nix::sys::termios::cfmakeraw(&mut t);
        nix::sys::termios::tcsetattr(fd, nix::sys::termios::SetArg::TCSANOW, &t)
            .expect("tcsetattr");
    }
    let cfg = Config::load(
        None,
        [
            ("NAVGATE_OUTPUT_RATE_HZ".to_string(), "10".to_string()),
            ("NAVGATE_GPS_BAUD".into(), "115200".into()),
        ]
        .into_iter(),
        &[],
    )
    .expect("config");
    let shutdown = Arc::new(AtomicBool::new(false));
    let io = PipelineIo {
        gps: gps_path,
        output: OutputTarget::Path {
            path: out_path,
            baud: 115200,
        },
        heartbeat: Default::default(),
        camera: None,
        snapshot: Default::default(),
    };
    let stop = shutdown.clone();
    let runner = std::thread::spawn(move || pipeline::run(&cfg, io, stop, |_| {}));

    let mut writer = std::fs::File::from(gps.master);
    let mut reader = std::fs::File::from(out.master);
    let (tx, rx) = std::sync::mpsc::channel::<(String, Instant)>();
    // Reader: timestamps each of our GGA lines as soon as it is complete.
    let read_thread = std::thread::spawn(move || {
        let mut buf = [0u8; 4096];
        let mut line = Vec::new();
        let deadline = Instant::now() + Duration::from_secs(600);
        while Instant::now() < deadline {
            let n = match reader.read(&mut buf) {
                Ok(0) | Err(_) => break,
                Ok(n) => n,
            };
            let now = Instant::now();
            for &b in &buf[..n] {
                line.push(b);
                if b == b'\n' {
                    let s = String::from_utf8_lossy(&line).to_string();
                    if let Some(rest) = s.strip_prefix("$GPGGA,") {
                        let tod = rest.split(',').next().unwrap_or("").to_string();
                        if tx.send((tod, now)).is_err() {
                            return;
                        }
                    }
                    line.clear();
                }
            }
        }
    });
    std::thread::sleep(Duration::from_millis(300));
    let mut sent = std::collections::HashMap::new();
    let start = Instant::now();
    for i in 0..epochs {
        let due = start + Duration::from_millis(u64::from(i) * 100);
        while Instant::now() < due {
            std::thread::sleep(Duration::from_micros(200));
        }
        let (tod, bytes) = epoch(i);
        writer.write_all(bytes.as_bytes()).expect("write epoch");
        sent.insert(tod, Instant::now());
    }
    std::thread::sleep(Duration::from_millis(500));
    shutdown.store(true, Ordering::Relaxed);
    let summary = runner.join().expect("pipeline thread").expect("pipeline");
    drop(writer);
    // The first epochs teach the gateway the receiver's cycle end (until then an epoch closes
    // when the next one starts); they are reported apart.
    const WARMUP: usize = 3;
    let mut all: Vec<(String, f64)> = Vec::new();
    while let Ok((tod, at)) = rx.try_recv() {
        if let Some(t0) = sent.get(&tod) {
            all.push((tod, at.duration_since(*t0).as_secs_f64() * 1e3));
        }
    }
    let warmup: Vec<String> = all
        .iter()
        .take(WARMUP)
        .map(|(_, ms)| format!("{ms:.1}"))
        .collect();
    println!("warm-up epochs (ms): {}", warmup.join(" "));
    let mut lat_ms: Vec<f64> = all.iter().skip(WARMUP).map(|(_, ms)| *ms).collect();
    drop(read_thread);
    lat_ms.sort_by(f64::total_cmp);
    assert!(!lat_ms.is_empty(), "no output read");
    let (p50, p90, p99, max) = (
        percentile(&lat_ms, 0.5),
        percentile(&lat_ms, 0.9),
        percentile(&lat_ms, 0.99),
        lat_ms[lat_ms.len() - 1],
    );
    println!(
        "epochs sent {epochs}, matched {}, dropped sentences {}",
        lat_ms.len(),
        summary.sentences_dropped
    );
    let worst: Vec<String> = lat_ms
        .iter()
        .rev()
        .take(5)
        .map(|ms| format!("{ms:.2}"))
        .collect();
    println!("worst 5 (ms): {}", worst.join(" "));
    println!("latency ms: p50 {p50:.3}  p90 {p90:.3}  p99 {p99:.3}  max {max:.3}");
    println!(
        "{}",
        serde_json::json!({"epochs": epochs, "matched": lat_ms.len(), "p50_ms": p50, "p90_ms": p90, "p99_ms": p99, "max_ms": max})
    );
}
