//! `trajectory.csv` (read and write; its text: [`crate::drive::trajectory`]) and `timing.csv`
//! (read).
//!
//! Columns are found by header name; extra columns are ignored. Numbers are written in Rust's
//! shortest round-trip form (so a written file reads back bit-exact); NaN is an empty field.

use super::{EvalError, TimingRow};
use crate::drive::{trajectory_csv, Source, TrajectoryRow};
use std::io::Write;
use std::path::Path;

/// Writes `rows` to `path` as `trajectory.csv`.
pub fn write_trajectory_csv(path: &Path, rows: &[TrajectoryRow]) -> Result<(), EvalError> {
    let io = |cause| EvalError::Io {
        path: path.to_path_buf(),
        cause,
    };
    let mut f = std::io::BufWriter::new(std::fs::File::create(path).map_err(io)?);
    f.write_all(trajectory_csv(rows).as_bytes()).map_err(io)?;
    f.flush().map_err(io)
}

fn read(path: &Path) -> Result<String, EvalError> {
    std::fs::read_to_string(path).map_err(|cause| EvalError::Io {
        path: path.to_path_buf(),
        cause,
    })
}

/// A header-indexed CSV: `(line number, fields)` per non-empty data line.
struct Table<'a> {
    path: &'a Path,
    names: Vec<&'a str>,
    rows: Vec<(usize, Vec<&'a str>)>,
}

impl<'a> Table<'a> {
    fn parse(path: &'a Path, text: &'a str) -> Result<Self, EvalError> {
        let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim()));
        let names: Vec<&str> = match lines.next() {
            Some((_, h)) if !h.is_empty() => h
                .trim_start_matches('#')
                .split(',')
                .map(str::trim)
                .collect(),
            _ => {
                return Err(EvalError::Parse {
                    path: path.to_path_buf(),
                    line: 1,
                    field: "header".into(),
                    detail: "empty file".into(),
                })
            }
        };
        let mut rows = Vec::new();
        for (n, l) in lines.filter(|(_, l)| !l.is_empty()) {
            let fields: Vec<&str> = l.split(',').map(str::trim).collect();
            if fields.len() != names.len() {
                return Err(EvalError::Parse {
                    path: path.to_path_buf(),
                    line: n,
                    field: "row".into(),
                    detail: format!("{} fields, the header has {}", fields.len(), names.len()),
                });
            }
            rows.push((n, fields));
        }
        Ok(Self { path, names, rows })
    }

    fn col(&self, name: &str) -> Result<usize, EvalError> {
        self.names
            .iter()
            .position(|n| *n == name)
            .ok_or_else(|| EvalError::Parse {
                path: self.path.to_path_buf(),
                line: 1,
                field: name.into(),
                detail: format!(
                    "header has no `{name}` column (found: {})",
                    self.names.join(",")
                ),
            })
    }

    fn err(&self, line: usize, field: &str, detail: String) -> EvalError {
        EvalError::Parse {
            path: self.path.to_path_buf(),
            line,
            field: field.into(),
            detail,
        }
    }

    /// Field `col` of a row; a short row is an error naming the line.
    fn field(&self, line: usize, fields: &[&'a str], col: usize) -> Result<&'a str, EvalError> {
        fields.get(col).copied().ok_or_else(|| {
            self.err(
                line,
                self.names[col],
                format!(
                    "row has {} fields, the header {}",
                    fields.len(),
                    self.names.len()
                ),
            )
        })
    }

    /// A number; empty or `nan` → NaN unless `required`.
    fn number(
        &self,
        line: usize,
        fields: &[&'a str],
        col: usize,
        required: bool,
    ) -> Result<f64, EvalError> {
        let s = self.field(line, fields, col)?;
        let name = self.names[col];
        if s.is_empty() && !required {
            return Ok(f64::NAN);
        }
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() || (!required && v.is_nan()) => Ok(v),
            _ => Err(self.err(
                line,
                name,
                format!(
                    "`{s}` is not a{} number",
                    if required { " finite" } else { "" }
                ),
            )),
        }
    }
}

/// Reads `trajectory.csv`; times must not decrease.
pub fn read_trajectory_csv(path: &Path) -> Result<Vec<TrajectoryRow>, EvalError> {
    let text = read(path)?;
    let table = Table::parse(path, &text)?;
    let names = [
        "t", "lat", "lon", "east", "north", "sigma_e", "sigma_n", "source",
    ];
    let mut c = [0usize; 8];
    for (c, n) in c.iter_mut().zip(names) {
        *c = table.col(n)?;
    }
    let mut out: Vec<TrajectoryRow> = Vec::with_capacity(table.rows.len());
    for (line, f) in &table.rows {
        let (line, f) = (*line, f.as_slice());
        let t_s = table.number(line, f, c[0], true)?;
        if let Some(prev) = out.last().filter(|p| t_s < p.t_s) {
            return Err(table.err(
                line,
                "t",
                format!("time {t_s} s is before the previous {} s", prev.t_s),
            ));
        }
        let src = table.field(line, f, c[7])?;
        let source = Source::parse(src).ok_or_else(|| {
            table.err(
                line,
                "source",
                format!("`{src}` is not one of gps, fused, vision, map, none"),
            )
        })?;
        out.push(TrajectoryRow {
            t_s,
            lat_deg: table.number(line, f, c[1], false)?,
            lon_deg: table.number(line, f, c[2], false)?,
            east_m: table.number(line, f, c[3], false)?,
            north_m: table.number(line, f, c[4], false)?,
            sigma_e_m: table.number(line, f, c[5], false)?,
            sigma_n_m: table.number(line, f, c[6], false)?,
            source,
        });
    }
    Ok(out)
}

/// Reads `timing.csv` (`frame,t,total_ms`, more columns allowed).
pub fn read_timing_csv(path: &Path) -> Result<Vec<TimingRow>, EvalError> {
    let text = read(path)?;
    let table = Table::parse(path, &text)?;
    let (cf, ct, cm) = (table.col("frame")?, table.col("t")?, table.col("total_ms")?);
    let mut out = Vec::with_capacity(table.rows.len());
    for (line, f) in &table.rows {
        let (line, f) = (*line, f.as_slice());
        let s = table.field(line, f, cf)?;
        let frame = s
            .parse::<u64>()
            .map_err(|_| table.err(line, "frame", format!("`{s}` is not a frame number")))?;
        let total_ms = table.number(line, f, cm, true)?;
        if total_ms < 0.0 {
            return Err(table.err(line, "total_ms", format!("{total_ms} is negative")));
        }
        out.push(TimingRow {
            frame,
            t_s: table.number(line, f, ct, true)?,
            total_ms,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drive::TRAJECTORY_HEADER;

    fn tmp(name: &str, text: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("navgate-evalcsv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let p = dir.join(name);
        std::fs::write(&p, text).expect("write");
        p
    }

    #[test]
    fn trajectory_round_trips_bit_exact_with_nan_as_empty() {
        let rows = vec![
            TrajectoryRow {
                t_s: 0.1,
                lat_deg: 40.123456789012,
                lon_deg: -3.1,
                east_m: 1.0 / 3.0,
                north_m: -2.5e-7,
                sigma_e_m: f64::NAN,
                sigma_n_m: 1.5,
                source: Source::Fused,
            },
            TrajectoryRow::empty(0.2),
        ];
        let text = trajectory_csv(&rows);
        assert!(text.ends_with("0.2,,,,,,,none\n"), "{text}");
        let back = read_trajectory_csv(&tmp("traj.csv", &text)).expect("reads back");
        let (a, b) = (back[0], rows[0]);
        assert_eq!(
            (
                a.t_s,
                a.lat_deg,
                a.lon_deg,
                a.east_m,
                a.north_m,
                a.sigma_n_m,
                a.source
            ),
            (
                b.t_s,
                b.lat_deg,
                b.lon_deg,
                b.east_m,
                b.north_m,
                b.sigma_n_m,
                b.source
            )
        );
        assert!(a.sigma_e_m.is_nan());
        assert!(back[1].east_m.is_nan() && back[1].source == Source::None);
    }

    #[test]
    fn bad_rows_name_file_line_and_field() {
        let h = format!("{TRAJECTORY_HEADER}\n");
        let cases = [
            (
                format!("{h}0,1,2,3,4,5,6,gps\n0.1,1,2,x,4,5,6,gps\n"),
                ":3: field `east`",
            ),
            (format!("{h}0,1,2,3,4,5,6,gnss\n"), ":2: field `source`"),
            (
                format!("{h}1,1,2,3,4,5,6,gps\n0.5,1,2,3,4,5,6,gps\n"),
                ":3: field `t`",
            ),
            (format!("{h}0,1,2,3\n"), ":2: field `row`"),
            ("t,east,north\n".to_string(), ":1: field `lat`"),
        ];
        for (i, (text, want)) in cases.iter().enumerate() {
            let e = read_trajectory_csv(&tmp(&format!("bad{i}.csv"), text)).expect_err("bad");
            let msg = e.to_string();
            assert!(msg.contains(&format!("bad{i}.csv{want}")), "{msg}");
        }
    }

    #[test]
    fn timing_reads_extra_columns() {
        let p = tmp(
            "timing.csv",
            "frame,t,total_ms,track_ms\n0,0.0,12.5,3\n1,0.1,14,4\n",
        );
        let rows = read_timing_csv(&p).expect("valid");
        assert_eq!(
            rows[1],
            TimingRow {
                frame: 1,
                t_s: 0.1,
                total_ms: 14.0
            }
        );
        let p = tmp("timing_bad.csv", "frame,t,total_ms\n0,0.0,-1\n");
        assert!(read_timing_csv(&p)
            .expect_err("negative")
            .to_string()
            .contains("total_ms"));
    }
}
