//! `report.md`: the figures of an [`EvalReport`] as Markdown tables.

use super::report::EvalReport;
use std::fmt::Write;

impl EvalReport {
    /// `report.md`: summary, drift, outages (with error against distance), frame time.
    pub fn to_markdown(&self, dataset: &str, run: &str) -> String {
        let mut s = String::new();
        let opt = |v: Option<f64>, d: usize| v.map_or("n/a".to_string(), |v| format!("{v:.d$}"));
        let _ = writeln!(
            s,
            "# navgate eval\n\n- dataset: `{dataset}`\n- run: `{run}`\n"
        );
        let align = if self.aligned {
            format!(
                "SE(2)-aligned (vision-only run): θ = {:.4} rad, t = ({:.3}, {:.3}) m",
                self.alignment.theta_rad, self.alignment.t_m[0], self.alignment.t_m[1]
            )
        } else {
            "unaligned (the run uses GPS)".to_string()
        };
        let _ = writeln!(s, "| figure | value |\n|---|---|");
        let rows = [
            ("frames matched", self.matched.len().to_string()),
            (
                "rows left out (no position / outside ground truth)",
                self.left_out.to_string(),
            ),
            ("reference frame", align),
            (
                "mean horizontal error",
                format!("{:.3} m", self.errors.mean),
            ),
            (
                "median horizontal error",
                format!("{:.3} m", self.errors.median),
            ),
            ("max horizontal error", format!("{:.3} m", self.errors.max)),
            (
                "mean error at the receiver's fix epochs",
                self.at_fix_epochs.map_or("n/a".to_string(), |(e, n)| {
                    format!("{:.3} m ({n} epochs)", e.mean)
                }),
            ),
            ("ATE (RMSE)", format!("{:.3} m", self.errors.rms)),
            ("ATE unaligned", format!("{:.3} m", self.ate_unaligned_m)),
            (
                "drift (KITTI-style, all lengths)",
                format!("{} %", opt(self.drift_pct, 3)),
            ),
            (
                "outage max error",
                format!("{} m", opt(self.outage_error_max_m(), 3)),
            ),
            (
                "outage max error / distance",
                format!("{} %", opt(self.outage_error_pct_max(), 3)),
            ),
        ];
        for (k, v) in rows {
            let _ = writeln!(s, "| {k} | {v} |");
        }
        let _ = writeln!(s, "\n## Drift\n");
        if self.drift.is_empty() {
            let _ = writeln!(
                s,
                "The ground-truth path is shorter than 100 m: no segment."
            );
        } else {
            let _ = writeln!(
                s,
                "| segment length (m) | segments | mean error (% of length) |\n|---|---|---|"
            );
            for d in &self.drift {
                let _ = writeln!(
                    s,
                    "| {:.0} | {} | {:.3} |",
                    d.length_m, d.segments, d.mean_pct
                );
            }
        }
        self.outages_markdown(&mut s, &opt);
        let _ = writeln!(s, "\n## Frame time\n");
        match self.timing {
            Some(t) => {
                let _ = writeln!(
                    s,
                    "| frames | median (ms) | p99 (ms) | max (ms) |\n|---|---|---|---|\n| {} | {:.3} | {:.3} | {:.3} |",
                    t.frames, t.median_ms, t.p99_ms, t.max_ms
                );
            }
            None => {
                let _ = writeln!(s, "No `timing.csv` in the run.");
            }
        }
        s
    }

    fn outages_markdown(&self, s: &mut String, opt: &dyn Fn(Option<f64>, usize) -> String) {
        let _ = writeln!(s, "\n## GPS outages\n");
        if self.outages.is_empty() {
            let _ = writeln!(
                s,
                "None: the GPS log always had a valid fix and the run never ran on vision alone."
            );
            return;
        }
        let _ = writeln!(
            s,
            "| # | start (s) | end (s) | duration (s) | distance (m) | max error (m) | max error (% of distance) | error at exit (m) |\n|---|---|---|---|---|---|---|---|"
        );
        for (k, o) in self.outages.iter().enumerate() {
            let _ = writeln!(
                s,
                "| {} | {:.3} | {:.3} | {:.3} | {:.2} | {} | {} | {} |",
                k + 1,
                o.t_start_s,
                o.t_end_s,
                o.duration_s(),
                o.distance_m,
                opt(o.max_error_m, 3),
                opt(o.max_error_pct, 3),
                opt(o.exit_error_m, 3)
            );
        }
        for (k, o) in self
            .outages
            .iter()
            .enumerate()
            .filter(|(_, o)| !o.samples.is_empty())
        {
            let _ = writeln!(
                s,
                "\n### Outage {}: error against distance since it began\n\n| distance (m) | t (s) | error (m) |\n|---|---|---|",
                k + 1
            );
            let mut last: Option<usize> = None;
            for tenth in 0..=10 {
                let target = o.distance_m * f64::from(tenth) / 10.0;
                let i = o
                    .samples
                    .partition_point(|x| x.since_start_m < target)
                    .min(o.samples.len() - 1);
                if last != Some(i) {
                    let x = o.samples[i];
                    let _ = writeln!(
                        s,
                        "| {:.2} | {:.3} | {:.3} |",
                        x.since_start_m, x.t_s, x.error_m
                    );
                    last = Some(i);
                }
            }
        }
    }
}
