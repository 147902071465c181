//! Text-file helpers shared by the readers: whole-file reads, `times.txt`, float rows, CSV headers.

use super::DatasetError;
use std::path::Path;

/// The whole file as UTF-8.
pub(crate) fn read_text(path: &Path) -> Result<String, DatasetError> {
    match std::fs::read(path) {
        Ok(bytes) => String::from_utf8(bytes).map_err(|e| DatasetError::Parse {
            path: path.to_path_buf(),
            line: 0,
            field: "text".into(),
            detail: format!("not UTF-8: {e}"),
        }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Err(DatasetError::Missing {
            path: path.to_path_buf(),
            what: "required file",
        }),
        Err(cause) => Err(DatasetError::Io {
            path: path.to_path_buf(),
            cause,
        }),
    }
}

/// Non-empty, non-`#` lines with their 1-based numbers, trimmed (also of `\r`).
pub(crate) fn data_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'))
}

/// A float field, or a [`DatasetError::Parse`] naming file, line and field.
pub(crate) fn parse_f64(
    path: &Path,
    line: usize,
    field: &str,
    s: &str,
) -> Result<f64, DatasetError> {
    let s = s.trim();
    s.parse::<f64>().map_err(|_| DatasetError::Parse {
        path: path.to_path_buf(),
        line,
        field: field.to_string(),
        detail: format!("`{s}` is not a number"),
    })
}

/// A float field that must be finite.
pub(crate) fn parse_finite(
    path: &Path,
    line: usize,
    field: &str,
    s: &str,
) -> Result<f64, DatasetError> {
    let v = parse_f64(path, line, field, s)?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(DatasetError::Parse {
            path: path.to_path_buf(),
            line,
            field: field.to_string(),
            detail: format!("`{}` is not finite", s.trim()),
        })
    }
}

/// `times.txt`: one time in seconds per line, strictly increasing (KITTI's format, also ours).
pub(crate) fn parse_times(path: &Path, text: &str) -> Result<Vec<f64>, DatasetError> {
    let mut times: Vec<f64> = Vec::new();
    for (line, l) in data_lines(text) {
        let t_s = parse_finite(path, line, "t", l)?;
        if let Some(&prev_s) = times.last() {
            if t_s <= prev_s {
                return Err(DatasetError::NonMonotonic {
                    path: path.to_path_buf(),
                    line,
                    t_s,
                    prev_s,
                });
            }
        }
        times.push(t_s);
    }
    Ok(times)
}

/// Exactly `n` whitespace-separated finite floats named `name[i]`.
pub(crate) fn parse_row<const N: usize>(
    path: &Path,
    line: usize,
    name: &str,
    text: &str,
) -> Result<[f64; N], DatasetError> {
    let fields: Vec<&str> = text.split_whitespace().collect();
    if fields.len() != N {
        return Err(DatasetError::Parse {
            path: path.to_path_buf(),
            line,
            field: name.to_string(),
            detail: format!("expected {N} numbers, found {}", fields.len()),
        });
    }
    let mut out = [0.0; N];
    for (i, (o, f)) in out.iter_mut().zip(&fields).enumerate() {
        *o = parse_finite(path, line, &format!("{name}[{i}]"), f)?;
    }
    Ok(out)
}

/// A CSV header: column positions by name (names trimmed; a leading `#` is ignored).
#[derive(Debug, Clone)]
pub(crate) struct CsvHeader {
    names: Vec<String>,
}

impl CsvHeader {
    pub(crate) fn parse(line: &str) -> Self {
        let line = line.trim().trim_start_matches('#');
        Self {
            names: line.split(',').map(|s| s.trim().to_string()).collect(),
        }
    }

    /// Column of `name`, or an error naming the file and the missing column.
    pub(crate) fn require(&self, path: &Path, name: &str) -> Result<usize, DatasetError> {
        self.names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| DatasetError::Parse {
                path: path.to_path_buf(),
                line: 1,
                field: name.to_string(),
                detail: format!(
                    "header has no `{name}` column (found: {})",
                    self.names.join(",")
                ),
            })
    }

    pub(crate) fn len(&self) -> usize {
        self.names.len()
    }
}

/// Splits a CSV data line and checks it has at least `min_fields` fields.
pub(crate) fn csv_fields<'a>(
    path: &Path,
    line: usize,
    text: &'a str,
    min_fields: usize,
) -> Result<Vec<&'a str>, DatasetError> {
    let fields: Vec<&str> = text.split(',').map(str::trim).collect();
    if fields.len() < min_fields {
        return Err(DatasetError::Parse {
            path: path.to_path_buf(),
            line,
            field: "row".into(),
            detail: format!(
                "expected {min_fields} comma-separated fields, found {}",
                fields.len()
            ),
        });
    }
    Ok(fields)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_must_strictly_increase_and_errors_name_the_line() {
        let p = Path::new("times.txt");
        assert_eq!(
            parse_times(p, "0.0\n0.1\r\n\n0.2\n").expect("valid"),
            vec![0.0, 0.1, 0.2]
        );
        let e = parse_times(p, "0.0\n0.2\n0.1\n").expect_err("decreasing");
        assert!(
            matches!(e, DatasetError::NonMonotonic { line: 3, .. }),
            "{e}"
        );
        let e = parse_times(p, "0.0\nabc\n").expect_err("not a number");
        assert!(e.to_string().contains("times.txt:2"), "{e}");
    }

    #[test]
    fn rows_need_exactly_n_numbers() {
        let p = Path::new("poses.txt");
        assert_eq!(
            parse_row::<3>(p, 1, "pose", "1 2 3").expect("3"),
            [1.0, 2.0, 3.0]
        );
        assert!(parse_row::<3>(p, 1, "pose", "1 2").is_err());
        let e = parse_row::<2>(p, 4, "pose", "1 nan").expect_err("nan");
        assert!(e.to_string().contains("pose[1]"), "{e}");
    }
}
