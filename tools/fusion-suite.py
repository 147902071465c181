#!/usr/bin/env python3
"""The fusion suite: scenarios rendered, replayed with GPS on and off, scored.

    tools/fusion-suite.py [--random N] [--first-seed S] [--minutes M]
                          [--scenarios city-loop,canyon,...] [--seconds S]
                          [--jobs 2] [--work DIR] [--reuse] [--table FILE] [--check]
                          [--navgate PATH]

For each scenario (the shipped ones named with --scenarios, then N random ones drawn by
`navgate sim --random SEED`), renders the dataset, runs `navgate replay --gps on` and
`--gps off` (deterministic: the graph in lockstep), and scores with `navgate eval`: the raw
receiver (`--baseline raw-gps`), dead reckoning through the gaps (`--baseline dead-reckoning`),
vision only online (`--gps off`, aligned) and corrected (`--gps off`, the corrected map), and
the fused output. Writes one Markdown table (one row per scenario, the seeds in it, so that
any row is reproduced by its own command) to --table (default: stdout) and, as the last
stdout line, one JSON object with every figure and the criteria:

- fused mean error at the receiver's fix epochs <= the raw receiver's;
- fused mean over all frames <= vision only online;
- outage exits <= 1 % of the outage's distance + 2 m in >= 90 % of all outages, none worse
  than 5 % + 5 m.

With --reuse (and --work), what does not depend on the fusion is taken from an earlier run in
the same folder when it is complete: the rendered dataset (when its command is the same), the
`--gps off` replay and the baselines' scores. The `--gps on` replay and its score always run.

With --check the exit status is 1 when a criterion fails. Needs a release build
(`cargo build --release`); python 3.9+, standard library only.
"""

import argparse
import concurrent.futures
import json
import pathlib
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
NAVGATE = ROOT / "target" / "release" / "navgate"


def run_json(args, log):
    """Runs navgate with `args`; its last stdout line as JSON (stderr and stdout to `log`)."""
    p = subprocess.run([str(NAVGATE), *map(str, args)], capture_output=True, text=True)
    log.write_text(p.stdout + p.stderr)
    if p.returncode != 0:
        tail = (p.stderr or p.stdout).strip().splitlines()[-1:] or ["(no output)"]
        raise RuntimeError(f"navgate {' '.join(map(str, args[:2]))}: {tail[0]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def cached_json(log, reuse):
    """The last stdout line of an earlier run's log as JSON, when reusing and it parses."""
    if not reuse or not log.is_file():
        return None
    lines = log.read_text().strip().splitlines()
    for line in reversed(lines):
        if line.startswith("{"):
            try:
                return json.loads(line)
            except json.JSONDecodeError:
                return None
    return None


def scenario(spec, work, minutes, seconds, reuse=False):
    """Renders, replays and scores one scenario; its figures."""
    kind, value = spec
    name = value if kind == "shipped" else f"random-{value}"
    d = work / name
    d.mkdir(parents=True, exist_ok=True)
    ds = d / "dataset"
    started = time.monotonic()
    if kind == "shipped":
        sim = ["sim", "--scenario", value, "--out", ds]
        if seconds:
            sim += ["--seconds", seconds]
    else:
        sim = ["sim", "--random", value, "--minutes", minutes, "--out", ds]
    command = " ".join(map(str, sim))
    stamp = d / "sim.command"
    same = reuse and stamp.is_file() and stamp.read_text() == command
    rendered = cached_json(d / "sim.log", same)
    if rendered is None:
        rendered = run_json(sim, d / "sim.log")
        stamp.write_text(command)
        same = False
    def once(args, log):
        return cached_json(d / log, same) or run_json(args, d / log)
    on = run_json(["replay", ds, "--gps", "on", "--out", d / "on"], d / "replay-on.log")
    once(["replay", ds, "--gps", "off", "--out", d / "off"], "replay-off.log")
    score = lambda args, log: run_json(["eval", ds, *args], d / log)
    fused = score(["--run", d / "on"], "eval-on.log")
    online = once(["eval", ds, "--run", d / "off"], "eval-off.log")
    corrected = once(["eval", ds, "--run", d / "off" / "corrected"], "eval-corrected.log")
    raw = once(["eval", ds, "--baseline", "raw-gps", "--report", d / "raw"], "eval-raw.log")
    dr = once(["eval", ds, "--baseline", "dead-reckoning", "--report", d / "dr"], "eval-dr.log")
    fusion = ((on.get("gps") or {}).get("fusion")) or {}
    return {
        "scenario": name,
        # The command that renders the row's dataset (its output folder left out).
        "command": " ".join(map(str, sim[:5] if kind == "random" else [*sim[:3], *sim[5:]])),
        "frames": rendered.get("frames"),
        "outage_seconds": rendered.get("outage_seconds"),
        "raw_at_fixes_m": raw.get("mean_error_at_fixes_m"),
        "vision_online_m": online.get("mean_error_m"),
        "vision_corrected_m": corrected.get("mean_error_m"),
        "fused_m": fused.get("mean_error_m"),
        "fused_at_fixes_m": fused.get("mean_error_at_fixes_m"),
        "resets": fusion.get("resets"),
        "outages": fused.get("outage_list") or [],
        "dead_reckoning_outages": dr.get("outage_list") or [],
        "wall_s": round(time.monotonic() - started, 1),
    }


def exit_ok(o, pct, metres):
    e = o.get("exit_error_m")
    return e is not None and e <= o["distance_m"] * pct / 100.0 + metres


def judge(rows):
    """The suite's criteria over `rows`."""
    failures = []
    for r in rows:
        if None not in (r["fused_at_fixes_m"], r["raw_at_fixes_m"]):
            if r["fused_at_fixes_m"] > r["raw_at_fixes_m"]:
                failures.append(f"{r['scenario']}: fused at fixes {r['fused_at_fixes_m']:.2f} m > raw {r['raw_at_fixes_m']:.2f} m")
        if None not in (r["fused_m"], r["vision_online_m"]):
            if r["fused_m"] > r["vision_online_m"]:
                failures.append(f"{r['scenario']}: fused {r['fused_m']:.2f} m > vision online {r['vision_online_m']:.2f} m")
    exits = [o for r in rows for o in r["outages"] if o.get("exit_error_m") is not None]
    good = sum(exit_ok(o, 1.0, 2.0) for o in exits)
    worst_ok = all(exit_ok(o, 5.0, 5.0) for o in exits)
    if exits and good < 0.9 * len(exits):
        failures.append(f"outage exits within 1 % + 2 m: {good} of {len(exits)} (< 90 %)")
    if not worst_ok:
        failures.append("an outage exit is worse than 5 % + 5 m")
    return {
        "outage_exits": len(exits),
        "exits_within_1pct_2m": good,
        "no_exit_worse_than_5pct_5m": worst_ok,
        "failures": failures,
    }


def fmt(v, digits=2):
    return "—" if v is None else f"{v:.{digits}f}"


def worst_exit(outages):
    exits = [o["exit_error_m"] for o in outages if o.get("exit_error_m") is not None]
    return max(exits) if exits else None


def table(rows):
    out = [
        "| scenario | outage s | raw at fixes | vision online | vision corrected | fused | fused at fixes | worst exit (dead reckoning) | resets |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        out.append(
            f"| `{r['command']}` | {fmt(r['outage_seconds'], 0)} | {fmt(r['raw_at_fixes_m'])} | "
            f"{fmt(r['vision_online_m'])} | {fmt(r['vision_corrected_m'])} | {fmt(r['fused_m'])} | "
            f"{fmt(r['fused_at_fixes_m'])} | {fmt(worst_exit(r['outages']), 1)} "
            f"({fmt(worst_exit(r['dead_reckoning_outages']), 1)}) | {r['resets']} |"
        )
    return "\n".join(out) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--random", type=int, default=0, help="random scenarios to draw")
    ap.add_argument("--first-seed", type=int, default=1, help="seed of the first random one")
    ap.add_argument("--minutes", type=float, default=3.0, help="drive of each random one")
    ap.add_argument("--scenarios", default="", help="shipped scenarios, comma-separated")
    ap.add_argument("--seconds", type=float, default=None, help="cut the shipped ones to this")
    ap.add_argument("--jobs", type=int, default=1, help="scenarios at once")
    ap.add_argument("--work", type=pathlib.Path, default=None, help="keep the runs here")
    ap.add_argument("--reuse", action="store_true", help="keep what the fusion does not change (with --work)")
    ap.add_argument("--table", type=pathlib.Path, default=None, help="write the table here")
    ap.add_argument("--check", action="store_true", help="exit 1 when a criterion fails")
    ap.add_argument("--navgate", type=pathlib.Path, default=None,
                    help="the binary to judge (default: this tree's release build)")
    a = ap.parse_args()
    global NAVGATE
    if a.navgate:
        NAVGATE = a.navgate.resolve()
    if not NAVGATE.is_file():
        sys.exit(f"{NAVGATE} missing: run cargo build --release")
    specs = [("shipped", s) for s in a.scenarios.split(",") if s]
    specs += [("random", a.first_seed + k) for k in range(a.random)]
    if not specs:
        sys.exit("nothing to run: give --scenarios and/or --random N")
    tmp = None
    if a.work is None:
        tmp = tempfile.TemporaryDirectory()
        work = pathlib.Path(tmp.name)
    else:
        work = a.work
    if a.reuse and a.work is None:
        sys.exit("--reuse needs --work DIR")
    started = time.monotonic()
    done, errors = {}, []
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, a.jobs)) as pool:
        futures = {pool.submit(scenario, s, work, a.minutes, a.seconds, a.reuse): k for k, s in enumerate(specs)}
        for f in concurrent.futures.as_completed(futures):
            k = futures[f]
            try:
                done[k] = f.result()
                print(f"suite: {done[k]['scenario']} done in {done[k]['wall_s']} s", file=sys.stderr)
            except (RuntimeError, json.JSONDecodeError) as e:
                errors.append(f"{specs[k][1]}: {e}")
    rows = [done[k] for k in sorted(done)]
    verdict = judge(rows)
    verdict["failures"] += errors
    text = table(rows)
    if a.table:
        a.table.write_text(text)
    else:
        sys.stdout.write(text)
    summary = {
        "scenarios": rows,
        **verdict,
        "passed": not verdict["failures"],
        "wall_s": round(time.monotonic() - started, 1),
    }
    print(json.dumps(summary))
    if tmp:
        tmp.cleanup()
    return 1 if a.check and verdict["failures"] else 0


if __name__ == "__main__":
    sys.exit(main())
