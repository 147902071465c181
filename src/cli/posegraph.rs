//! `navgate posegraph FILE [--method mlr|gauss-newton|linear] [--init auto|odometry|lago]
//! [--out FILE] [--ground-truth FILE]`: optimises a 2D pose graph; a summary line, then one
//! JSON object on the last line.

use super::PosegraphArgs;
use crate::slam::graph::{self, align, Method, Options};
use anyhow::Context;
use std::io::Write;
use std::process::ExitCode;
use std::time::Instant;

fn read_graph(
    path: &std::path::Path,
    format: Option<graph::Format>,
) -> anyhow::Result<(graph::PoseGraph, graph::Format)> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let parsed = match format {
        Some(f) => graph::parse_as(&text, f).map(|g| (g, f)),
        None => graph::parse(&text),
    };
    parsed.with_context(|| format!("{}: not a pose graph", path.display()))
}

fn method_name(m: Method) -> &'static str {
    match m {
        Method::Mlr => "mlr",
        Method::GaussNewton => "gauss-newton",
        Method::Linear => "linear",
    }
}

pub(super) fn posegraph(args: PosegraphArgs) -> anyhow::Result<ExitCode> {
    let (mut g, format) = read_graph(&args.file, args.format)?;
    let truth = match &args.ground_truth {
        Some(p) => Some(read_graph(p, None)?.0),
        None => None,
    };
    let options = Options {
        method: args.method,
        init: args.init,
        max_iterations: args.max_iterations,
        ..Options::default()
    };
    let start = Instant::now();
    let report = graph::optimise(&mut g, &options)
        .with_context(|| format!("{}: cannot optimise", args.file.display()))?;
    let ms = start.elapsed().as_secs_f64() * 1e3;
    if let Some(out) = &args.out {
        std::fs::write(out, graph::write_g2o(&g))
            .with_context(|| format!("cannot write {}", out.display()))?;
    }
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let init = if report.lago { "lago" } else { "odometry" };
    writeln!(
        out,
        "{}: {} nodes, {} edges ({}); {} from {init}: cost {:.6e} → {:.6e} (after init {:.6e}) in {} iterations, {ms:.1} ms{}",
        args.file.display(),
        g.nodes.len(),
        g.edges.len(),
        format.name(),
        method_name(args.method),
        report.initial_cost,
        report.final_cost,
        report.init_cost,
        report.iterations,
        if report.converged { "" } else { " (not converged)" }
    )?;
    let mut json = serde_json::json!({
        "file": args.file.display().to_string(),
        "format": format.name(),
        "nodes": g.nodes.len(),
        "edges": g.edges.len(),
        "method": method_name(args.method),
        "init": init,
        "initial_cost": report.initial_cost,
        "init_cost": report.init_cost,
        "final_cost": report.final_cost,
        "iterations": report.iterations,
        "converged": report.converged,
        "ms": ms,
    });
    if let Some(truth) = truth {
        let e = align::aligned_errors(&g.nodes, &truth.nodes).with_context(|| {
            format!(
                "ground truth has {} nodes, the graph {}",
                truth.nodes.len(),
                g.nodes.len()
            )
        })?;
        writeln!(
            out,
            "against ground truth (rigidly aligned): RMS position {:.4} m, max {:.4} m, RMS heading {:.4}°",
            e.rms_position_m,
            e.max_position_m,
            e.rms_heading_rad.to_degrees()
        )?;
        json["rms_position_m"] = e.rms_position_m.into();
        json["max_position_m"] = e.max_position_m.into();
        json["rms_heading_deg"] = e.rms_heading_rad.to_degrees().into();
    }
    writeln!(out, "{json}")?;
    Ok(ExitCode::SUCCESS)
}
