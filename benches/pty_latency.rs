//! Sentence in → corrected sentence out through ptys, end to end through the real pipeline
//! (reader thread, core thread, writer thread, kernel ptys on both sides).
//!
//! A 10 Hz receiver epoch (GGA + RMC) is written into the GPS pty; the latency of an epoch is
//! from the moment its last byte was written to the moment our GGA for it has been read in full
//! from the navigator pty; the output period's jitter is how far the intervals between our
//! GGAs stray from 100 ms. `cargo bench --bench pty_latency [-- --epochs N] [--slam]`; prints
//! the distribution and, last, one JSON line.
//!
//! `--slam`: the whole daemon — the simulator renders `city-loop` live as the camera, the SLAM
//! and the GPS fusion run, and the epochs follow the scenario's route (its ground truth at 10 Hz),
//! so each cycle carries the fused estimate.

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

/// `ddmm.mmmmm,H` of a latitude (`deg_digits` 2) or longitude (3).
fn coord(deg: f64, deg_digits: usize, pos: char, neg: char) -> String {
    let a = deg.abs();
    let d = a.floor();
    let m = (a - d) * 60.0;
    let h = if deg < 0.0 { neg } else { pos };
    format!("{:0w$}{m:08.5},{h}", d as u32, w = deg_digits)
}

/// Epoch `i` (at `i / 10` s after 10:00:00, the scenarios' start) at `(lat, lon)`.
fn epoch_at(i: u32, lat: f64, lon: f64, speed_mps: f64, course_deg: f64) -> (String, String) {
    let (s, ds) = (i / 10, i % 10);
    let tod = format!(
        "{:02}{:02}{:02}.{}0",
        10 + s / 3600,
        (s / 60) % 60,
        s % 60,
        ds
    );
    let (la, lo) = (coord(lat, 2, 'N', 'S'), coord(lon, 3, 'E', 'W'));
    let knots = speed_mps / 0.514_444;
    let bytes = with_cs(&format!("GPGGA,{tod},{la},{lo},1,08,0.9,545.4,M,46.9,M,,"))
        + &with_cs(&format!(
            "GPRMC,{tod},A,{la},{lo},{knots:.2},{course_deg:.1},140524,,,A"
        ));
    (tod, bytes)
}

/// Epoch `i` of a vehicle creeping north at 1.85 m/s from 48.1173° N, 11.5167° E.
fn epoch(i: u32) -> (String, String) {
    epoch_at(
        i,
        48.1173 + f64::from(i) * 1e-4 / 60.0,
        11.516_666_7,
        1.85,
        0.0,
    )
}

/// The route's (lat, lon, speed m/s, course °) at a drive time.
type RouteAt = dyn Fn(f64) -> (f64, f64, f64, f64);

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
    let slam = std::env::args().any(|a| a == "--slam");
    let world = slam.then(|| navgate::cli::sim_world("city-loop").expect("city-loop"));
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
    let pacing = navgate::sensors::camera::Pacing::now(1.0);
    let mut io = io;
    let mut route_at: Option<Box<RouteAt>> = None;
    if let Some((sc, rig, world, seconds)) = world {
        let o = sc.origin;
        let ltp = navgate::geo::LocalTangentPlane::new(navgate::geo::Wgs84::new(
            o.lat_deg, o.lon_deg, o.h_m,
        ))
        .expect("origin");
        let world = Arc::new(world);
        let w = world.clone();
        route_at = Some(Box::new(move |t: f64| {
            let a = navgate::sim::truth::truth_at(&w.route, &ltp, t);
            let b = navgate::sim::truth::truth_at(&w.route, &ltp, t + 0.1);
            let (de, dn) = (b.east_m - a.east_m, b.north_m - a.north_m);
            let course = de.atan2(dn).to_degrees().rem_euclid(360.0);
            (a.lat_deg, a.lon_deg, de.hypot(dn) / 0.1, course)
        }));
        io.camera = Some(navgate::pipeline::CameraInput {
            source: Box::new(navgate::sensors::sim_camera::SimCamera::new(
                world, rig, pacing, seconds,
            )),
            pacing,
            name: "simulator city-loop".into(),
            estimator: navgate::slam::EstimatorConfig::default(),
            route: None,
        });
    }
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
    let mut sent = std::collections::HashMap::new();
    let start = match route_at {
        Some(_) => pacing.start,
        None => {
            std::thread::sleep(Duration::from_millis(300));
            Instant::now()
        }
    };
    for i in 0..epochs {
        let due = start + Duration::from_millis(u64::from(i) * 100);
        while Instant::now() < due {
            std::thread::sleep(Duration::from_micros(200));
        }
        let (tod, bytes) = match &route_at {
            Some(at) => {
                let (lat, lon, v, c) = at(f64::from(i) / 10.0);
                epoch_at(i, lat, lon, v, c)
            }
            None => epoch(i),
        };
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
    let mut arrivals: Vec<Instant> = Vec::new();
    while let Ok((tod, at)) = rx.try_recv() {
        arrivals.push(at);
        if let Some(t0) = sent.get(&tod) {
            all.push((tod, at.duration_since(*t0).as_secs_f64() * 1e3));
        }
    }
    // Output period jitter: |interval − 100 ms| between consecutive GGAs after the warm-up,
    // while the receiver still sends (after its last epoch the schedule waits a quarter period
    // for the next one, by design).
    let last_sent = sent.values().max().copied();
    arrivals.retain(|a| last_sent.is_some_and(|l| *a <= l + Duration::from_millis(10)));
    let mut jitter_ms: Vec<f64> = arrivals
        .windows(2)
        .skip(WARMUP)
        .map(|w| (w[1].duration_since(w[0]).as_secs_f64() * 1e3 - 100.0).abs())
        .collect();
    jitter_ms.sort_by(f64::total_cmp);
    // The same for our writes of the epochs (what the output's schedule follows).
    let mut written: Vec<Instant> = sent.values().copied().collect();
    written.sort();
    let mut input_jitter_ms: Vec<f64> = written
        .windows(2)
        .map(|w| (w[1].duration_since(w[0]).as_secs_f64() * 1e3 - 100.0).abs())
        .collect();
    input_jitter_ms.sort_by(f64::total_cmp);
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
    let (j50, j99, jmax) = match jitter_ms.last() {
        Some(m) => (
            percentile(&jitter_ms, 0.5),
            percentile(&jitter_ms, 0.99),
            *m,
        ),
        None => (f64::NAN, f64::NAN, f64::NAN),
    };
    println!("output period jitter ms: p50 {j50:.3}  p99 {j99:.3}  max {jmax:.3}");
    let input_max = input_jitter_ms.last().copied().unwrap_or(f64::NAN);
    println!(
        "input (epoch writes) jitter ms: p99 {:.3}  max {input_max:.3}",
        percentile(&input_jitter_ms, 0.99)
    );
    let vision = summary.vision.as_ref().map(|v| {
        serde_json::json!({"frames": v.slam.estimator.frames, "frames_dropped": v.frames_dropped, "fused": v.slam.estimator.gps.fused, "kinds": summary.gateway})
    });
    if let Some(v) = &vision {
        println!("with the SLAM: {v}");
    }
    println!(
        "{}",
        serde_json::json!({"epochs": epochs, "slam": slam, "matched": lat_ms.len(), "p50_ms": p50, "p90_ms": p90, "p99_ms": p99, "max_ms": max, "jitter_p50_ms": j50, "jitter_p99_ms": j99, "jitter_max_ms": jmax, "input_jitter_max_ms": input_max, "vision": vision})
    );
}
