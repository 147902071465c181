//! Pose-graph text formats (pure: `&str` in, `String` out). Angles in radians, `y` read as `z`.
//! - g2o: `VERTEX_SE2 id x y θ`, `EDGE_SE2 i j dx dy dθ I11 I12 I13 I22 I23 I33` (upper
//!   triangle of `Ω`); `FIX id` is accepted (node 0 is the gauge anyway).
//! - TORO: `VERTEX2 id x y θ`, `EDGE2 i j dx dy dθ I11 I12 I22 I33 I13 I23`.
//! - iSAM: `ODOMETRY|LOOP|EDGE2 i j dx dy dθ sxx sxy sxt syy syt stt`, the upper-triangular
//!   square-root information `R`, `Ω = Rᵀ·R`; no vertices.
//!
//! Files without vertices are initialised by chaining odometry edges `i → i+1`. Vertex ids
//! must be `0..N`.

use super::{Edge2, GraphError, Pose2, PoseGraph};
use nalgebra::Matrix3;
use std::fmt::Write;

/// A text format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    G2o,
    Toro,
    Isam,
}

impl Format {
    pub fn name(self) -> &'static str {
        match self {
            Format::G2o => "g2o",
            Format::Toro => "toro",
            Format::Isam => "isam",
        }
    }
}

fn err(line: usize, message: impl Into<String>) -> GraphError {
    GraphError::Parse {
        line,
        message: message.into(),
    }
}

fn records(text: &str) -> impl Iterator<Item = (usize, Vec<&str>)> {
    text.lines().enumerate().filter_map(|(k, l)| {
        let fields: Vec<&str> = l.split_whitespace().collect();
        match fields.first() {
            None => None,
            Some(f) if f.starts_with('#') => None,
            Some(_) => Some((k + 1, fields)),
        }
    })
}

/// The information of a numeric tail in `format`'s layout (6 values).
fn information(format: Format, v: &[f64]) -> Matrix3<f64> {
    match format {
        Format::G2o => Matrix3::new(v[0], v[1], v[2], v[1], v[3], v[4], v[2], v[4], v[5]),
        Format::Toro => Matrix3::new(v[0], v[1], v[4], v[1], v[2], v[5], v[4], v[5], v[3]),
        Format::Isam => {
            let r = Matrix3::new(v[0], v[1], v[2], 0.0, v[3], v[4], 0.0, 0.0, v[5]);
            r.transpose() * r
        }
    }
}

fn positive_definite(m: &Matrix3<f64>) -> bool {
    m.iter().all(|v| v.is_finite()) && m.cholesky().is_some()
}

/// The format from the tags: g2o and TORO by their vertex/edge tags, iSAM by `ODOMETRY`/`LOOP`;
/// a file of bare `EDGE2` lines is TORO when its first line's information reads positive
/// definite that way, else iSAM.
pub fn detect(text: &str) -> Result<Format, GraphError> {
    let mut edge2 = None;
    for (line, f) in records(text) {
        match f[0] {
            "VERTEX_SE2" | "EDGE_SE2" => return Ok(Format::G2o),
            "VERTEX2" => return Ok(Format::Toro),
            "ODOMETRY" | "LOOP" => return Ok(Format::Isam),
            "EDGE2" if edge2.is_none() => edge2 = Some((line, f)),
            _ => {}
        }
    }
    let (line, f) = edge2.ok_or(GraphError::UnknownFormat)?;
    let v = numbers(line, &f, 11)?;
    Ok(if positive_definite(&information(Format::Toro, &v[5..])) {
        Format::Toro
    } else {
        Format::Isam
    })
}

/// Parses after [`detect`]; returns the graph and the format found.
pub fn parse(text: &str) -> Result<(PoseGraph, Format), GraphError> {
    let format = detect(text)?;
    Ok((parse_as(text, format)?, format))
}

fn numbers(line: usize, f: &[&str], count: usize) -> Result<Vec<f64>, GraphError> {
    if f.len() != count + 1 {
        return Err(err(
            line,
            format!("{} needs {count} values, found {}", f[0], f.len() - 1),
        ));
    }
    f[1..]
        .iter()
        .enumerate()
        .map(|(k, s)| match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(err(
                line,
                format!("{} value {} is not a finite number: {s:?}", f[0], k + 1),
            )),
        })
        .collect()
}

fn index(line: usize, tag: &str, v: f64) -> Result<usize, GraphError> {
    if v >= 0.0 && v.fract() == 0.0 && v < u32::MAX as f64 {
        Ok(v as usize)
    } else {
        Err(err(
            line,
            format!("{tag} id {v} is not a non-negative integer"),
        ))
    }
}

/// Parses `text` as `format`.
pub fn parse_as(text: &str, format: Format) -> Result<PoseGraph, GraphError> {
    let (vertex_tag, edge_tags): (&str, &[&str]) = match format {
        Format::G2o => ("VERTEX_SE2", &["EDGE_SE2"]),
        Format::Toro => ("VERTEX2", &["EDGE2"]),
        Format::Isam => ("", &["ODOMETRY", "LOOP", "EDGE2"]),
    };
    let mut vertices: Vec<(usize, usize, Pose2)> = Vec::new();
    let mut edges: Vec<(usize, Edge2)> = Vec::new();
    for (line, f) in records(text) {
        let tag = f[0];
        if tag == vertex_tag {
            let v = numbers(line, &f, 4)?;
            vertices.push((line, index(line, tag, v[0])?, Pose2::new(v[1], v[2], v[3])));
        } else if edge_tags.contains(&tag) {
            let v = numbers(line, &f, 11)?;
            let (i, j) = (index(line, tag, v[0])?, index(line, tag, v[1])?);
            if i == j {
                return Err(err(line, format!("{tag} joins node {i} to itself")));
            }
            let information = information(format, &v[5..]);
            if !positive_definite(&information) {
                return Err(err(
                    line,
                    format!("{tag} information is not positive definite"),
                ));
            }
            let z = Pose2::new(v[2], v[3], v[4]);
            edges.push((
                line,
                Edge2 {
                    i,
                    j,
                    z,
                    information,
                },
            ));
        } else if format == Format::G2o && tag == "FIX" {
        } else {
            return Err(err(
                line,
                format!("unsupported record {tag:?} in a {} file", format.name()),
            ));
        }
    }
    let nodes = if vertices.is_empty() {
        let n = edges
            .iter()
            .map(|(_, e)| e.i.max(e.j) + 1)
            .max()
            .unwrap_or(0);
        chain_odometry(n, &edges)?
    } else {
        let n = vertices.len();
        let mut nodes = vec![None; n];
        for &(line, id, pose) in &vertices {
            let slot = nodes
                .get_mut(id)
                .ok_or_else(|| err(line, format!("vertex id {id} not in 0..{n}")))?;
            if slot.replace(pose).is_some() {
                return Err(err(line, format!("vertex id {id} given twice")));
            }
        }
        nodes.into_iter().flatten().collect()
    };
    for (line, e) in &edges {
        if e.i.max(e.j) >= nodes.len() {
            return Err(err(
                *line,
                format!("edge {} → {} names a node without a vertex", e.i, e.j),
            ));
        }
    }
    Ok(PoseGraph {
        nodes,
        edges: edges.into_iter().map(|(_, e)| e).collect(),
    })
}

/// `X_0 = identity`, `X_k = X_{k−1} ∘ Z_{k−1,k}` (an edge `k → k−1` is inverted).
fn chain_odometry(n: usize, edges: &[(usize, Edge2)]) -> Result<Vec<Pose2>, GraphError> {
    let mut step: Vec<Option<Pose2>> = vec![None; n];
    for (_, e) in edges {
        if e.j == e.i + 1 && step[e.j].is_none() {
            step[e.j] = Some(e.z);
        } else if e.i == e.j + 1 && step[e.i].is_none() {
            step[e.i] = Some(e.z.inverse());
        }
    }
    let mut nodes = Vec::with_capacity(n);
    nodes.push(Pose2::IDENTITY);
    for (k, s) in step.iter().enumerate().skip(1) {
        let s = s.ok_or(GraphError::MissingOdometry { node: k })?;
        let next = nodes[k - 1].compose(&s);
        nodes.push(next);
    }
    nodes.truncate(n);
    Ok(nodes)
}

/// g2o text: every vertex, then every edge; numbers in shortest round-trip form.
pub fn write_g2o(graph: &PoseGraph) -> String {
    let mut s = String::new();
    for (k, p) in graph.nodes.iter().enumerate() {
        let _ = writeln!(s, "VERTEX_SE2 {k} {} {} {}", p.x, p.z, p.theta);
    }
    for e in &graph.edges {
        let o = &e.information;
        let _ = writeln!(
            s,
            "EDGE_SE2 {} {} {} {} {} {} {} {} {} {} {}",
            e.i,
            e.j,
            e.z.x,
            e.z.z,
            e.z.theta,
            o[(0, 0)],
            o[(0, 1)],
            o[(0, 2)],
            o[(1, 1)],
            o[(1, 2)],
            o[(2, 2)]
        );
    }
    s
}

#[cfg(test)]
mod tests;
