#!/usr/bin/env python3
"""The route-map suite: bus-line learnt on day 1, driven on other days, scored.

    tools/route-map-suite.py [--work DIR] [--stages render,learn,drive] [--reuse]
                             [--jobs 2] [--navgate PATH] [--table FILE]

The days are variants of the shipped `bus-line` scenario, written to DIR/<day>/scenario.toml
by text edits of the shipped file (so they follow it when it changes):

| day | what changes | laps | light | used for |
|---|---|---|---|---|
| day1 | nothing (the city's `seed`) | 1 | 08:00 | learnt with GPS: version 1 |
| day2 | `drive_seed` 2 | 2 | 13:00, then 22:00 (night) | with GPS + map; no GPS, map only |
| cold-S | day2 from drive time S (one inside the underpass) | 60 s | 13:00 | cold starts without GPS |
| other | another city (`seed` 77, same streets) | 1 (120 s) | 09:00 | false relocalisations |
| day3 | `drive_seed` 3, one block rebuilt (`[[change]]`) | 1 | 10:00 | refresh: version 2 |
| day4 | `drive_seed` 4, the same block rebuilt | 1 | 16:00 | no GPS, map version 2 |

Stages: `render` (navgate sim), then `drive`: the store in DIR/maps.sqlite made anew, day1
learnt (`replay --gps on --route bus-line --learn`), exported; day2 with GPS and the map,
day2 / the other city / each cold start with the map and no GPS, the other city with GPS
and the map; day3 learnt (a refresh: version 2); day4 without GPS on version 2, scored in
the sections day3 found changed; rollback to version 1 and its export compared with the
first, byte for byte. Figures are computed from each run's trajectory.csv and map.csv
against the ground truth: mean and max error over the placed frames, inside the no-fix
spans of the receiver's log, the longest path between map constraints. With --reuse a dataset whose scenario is
unchanged is not rendered again. The last stdout line is one JSON object with every figure.
Needs a release build; python 3.9+, standard library only.
"""

import argparse
import bisect
import concurrent.futures
import csv
import math
import json
import pathlib
import re
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parent.parent
NAVGATE = ROOT / "target" / "release" / "navgate"
SHIPPED = ROOT / "config" / "scenarios" / "bus-line.toml"
ROUTE = "bus-line"
# The rebuilt block of day 3 and 4: the inner leg's first block (i = 3..4 on j = 1).
CHANGE = "[[change]]\nspans = [[[3, 1], [4, 1]]]\nseed = 5\n"


def lighting(hours):
    return "".join(
        f"[[lighting]]\ntime_of_day_h = {h}\nsun = 0.9\nsky = 0.30\n\n" for h in hours
    )


def variant(text, *, seed=None, drive_seed=None, laps=1, hours=(8.0,), change=False,
            duration_s=None):
    """bus-line.toml with the day's edits."""
    s = re.sub(r"(?ms)^\[\[lighting\]\]\n.*?(?=^\[(?!\[lighting))", "", text)
    s = s.replace("[city]\n", lighting(hours) + "[city]\n", 1)
    s = re.sub(r"(?m)^laps = \d+", f"laps = {laps}", s)
    extra = ""
    if seed is not None:
        s = re.sub(r"(?m)^seed = \d+", f"seed = {seed}", s, count=1)
    if drive_seed is not None:
        extra += f"drive_seed = {drive_seed}\n"
    if duration_s is not None:
        extra += f"duration_s = {duration_s}\n"
    s = s.replace("[origin]\n", extra + "\n[origin]\n", 1) if extra else s
    if change:
        s = s.replace("[gps]\n", CHANGE + "\n[gps]\n", 1)
    return s


DAYS = {
    "day1": dict(laps=1, hours=(8.0,)),
    "day2": dict(drive_seed=2, laps=2, hours=(13.0, 22.0)),
    "other": dict(seed=77, laps=1, hours=(9.0,), duration_s=120.0),
    "day3": dict(drive_seed=3, laps=1, hours=(10.0,), change=True),
    "day4": dict(drive_seed=4, laps=1, hours=(16.0,), change=True),
}
# The cold starts: day 2 rendered from these drive times for 60 s (85 s: 4 s into the
# underpass; the others on open streets, between stops).
COLD_STARTS_S = (30.0, 85.0, 160.0, 230.0, 300.0, 370.0)
COLD_SECONDS = 60.0


def run(args, log, check=True):
    """navgate with `args`; its last stdout line as JSON (all output to `log`)."""
    p = subprocess.run([str(NAVGATE), *map(str, args)], capture_output=True, text=True)
    log.write_text(p.stdout + p.stderr)
    if check and p.returncode != 0:
        tail = (p.stderr or p.stdout).strip().splitlines()[-1:] or ["(no output)"]
        raise RuntimeError(f"navgate {' '.join(map(str, args[:2]))}: {tail[0]}")
    lines = [l for l in p.stdout.strip().splitlines() if l.startswith("{")]
    return json.loads(lines[-1]) if lines else None


def render(work, day, reuse):
    d = work / day
    d.mkdir(parents=True, exist_ok=True)
    base = "day2" if day.startswith("cold-") else day
    text = variant(SHIPPED.read_text(), **DAYS[base])
    scenario = d / "scenario.toml"
    ds = d / "dataset"
    if reuse and scenario.is_file() and scenario.read_text() == text and (ds / "times.txt").is_file():
        return day, "reused"
    scenario.write_text(text)
    args = ["sim", "--scenario", scenario, "--out", ds, "--threads", 1]
    if day.startswith("cold-"):
        start = float(day.split("-", 1)[1])
        args += ["--from", start, "--seconds", start + COLD_SECONDS]
    run(args, d / "sim.log")
    return day, "rendered"


def read_truth(ds):
    """Ground truth rows: (t, lat, lon), path length from the start (metres)."""
    rows, path, prev = [], 0.0, None
    with open(ds / "groundtruth.csv") as f:
        for r in csv.DictReader(f):
            e, n = float(r["east"]), float(r["north"])
            if prev:
                path += math.hypot(e - prev[0], n - prev[1])
            prev = (e, n)
            rows.append((float(r["t"]), float(r["lat"]), float(r["lon"]), path))
    return rows


def no_fix_spans(ds):
    """Drive-time spans without a receiver fix (GGA quality 0: the underpass, the GPS-less
    street), from the dataset's NMEA log."""
    spans, start, t0 = [], None, None
    for line in open(ds / "gps.nmea", errors="replace"):
        f = line.split(",")
        if len(f) < 7 or not f[0].endswith("GGA") or len(f[1]) < 6:
            continue
        t = int(f[1][:2]) * 3600 + int(f[1][2:4]) * 60 + float(f[1][4:])
        t0 = t if t0 is None else t0
        t -= t0
        if f[6] == "0" and start is None:
            start = t
        elif f[6] != "0" and start is not None:
            spans.append((start, t))
            start = None
    return spans


def errors(ds, run, t0=0.0):
    """Per placed frame: (t, error m, source, truth in the run's plane (east, north), path m)."""
    truth = read_truth(ds)
    times = [r[0] for r in truth]
    out = []
    with open(run / "trajectory.csv") as f:
        for r in csv.DictReader(f):
            if r["lat"] in ("", "nan", "NaN"):
                continue
            t = float(r["t"])
            k = min(bisect.bisect_left(times, t - 1e-6), len(truth) - 1)
            _, lat, lon, path = truth[k]
            m_lat = 111_132.954 - 559.822 * math.cos(2 * math.radians(lat))
            m_lon = 111_412.84 * math.cos(math.radians(lat))
            de = (lon - float(r["lon"])) * m_lon
            dn = (lat - float(r["lat"])) * m_lat
            e, n = float(r["east"]) + de, float(r["north"]) + dn
            out.append((t, math.hypot(de, dn), r["source"], (e, n), path))
    return out


def constraint_gaps(ds, run):
    """Longest path between map constraints (and from the last to the end), metres."""
    truth = read_truth(ds)
    times = [r[0] for r in truth]
    path_at = lambda t: truth[min(bisect.bisect_left(times, t), len(truth) - 1)][3]
    with open(run / "map.csv") as f:
        taken = [float(r["t"]) for r in csv.DictReader(f)
                 if r["outcome"] in ("constraint", "placed", "relocalised")]
    if not taken:
        return None
    marks = [path_at(t) for t in taken] + [truth[-1][3]]
    return max(b - a for a, b in zip(marks, marks[1:]))


def summary(ds, run, extents=None):
    e = errors(ds, run)
    if not e:
        return {"placed_frames": 0}
    spans = no_fix_spans(ds)
    inside = [x for x in e if any(a <= x[0] <= b for a, b in spans)]
    out = {
        "placed_frames": len(e),
        "mean_m": sum(x[1] for x in e) / len(e),
        "max_m": max(x[1] for x in e),
        "max_without_fix_m": max((x[1] for x in inside), default=None),
        "mean_without_fix_m": sum(x[1] for x in inside) / len(inside) if inside else None,
        "map_share": sum(x[2] == "map" for x in e) / len(e),
        "longest_without_constraint_m": constraint_gaps(ds, run),
    }
    if extents:
        near = lambda p, b, m=10.0: b[0] - m <= p[0] <= b[2] + m and b[1] - m <= p[1] <= b[3] + m
        sec = [x[1] for x in e if any(near(x[3], b) for b in extents)]
        out["changed_frames"] = len(sec)
        out["changed_mean_m"] = sum(sec) / len(sec) if sec else None
        out["changed_max_m"] = max(sec) if sec else None
    return out


def replay(work, name, day, store, gps, learn=False):
    ds = work / day / "dataset"
    out = work / "runs" / name
    args = ["replay", ds, "--gps", gps, "--route", ROUTE, "--maps-store", store, "--out", out]
    if learn:
        args.append("--learn")
    j = run(args, work / "runs" / f"{name}.log")
    return j, ds, out


def stages_learn_drive(work, jobs):
    store = work / "maps.sqlite"
    for f in work.glob("maps.sqlite*"):
        f.unlink()
    (work / "runs").mkdir(exist_ok=True)
    res = {}
    j, ds, out = replay(work, "day1-learn", "day1", store, "on", learn=True)
    learnt = j["route"]["learnt"]
    res["day1"] = {**summary(ds, out), "map": learnt,
                   "kb_per_km": learnt["bytes"] / 1024 / (learnt["summary"]["length_m"] / 1000)}
    corrected = run(["eval", ds, "--run", out / "corrected"], work / "runs" / "day1-corrected.log")
    res["day1"]["map_mean_m"] = corrected["mean_error_m"]
    res["day1"]["map_max_m"] = corrected["max_error_m"]
    v1 = learnt["version"]
    export_v1 = work / "v1.ngmap"
    run(["maps", "export", ROUTE, export_v1, "--store", store], work / "runs" / "export-v1.log")
    drives = [("day2-gps-map", "day2", "on"), ("day2-map", "day2", "off"),
              ("other-map", "other", "off"), ("other-gps-map", "other", "on")]
    drives += [(f"{d}-map", d, "off") for d in sorted((p.name for p in work.glob("cold-*")))]

    def drive(spec):
        name, day, gps = spec
        j, ds, out = replay(work, name, day, store, gps)
        return name, {**summary(ds, out), "use": j["route"]["use"]}

    with concurrent.futures.ThreadPoolExecutor(jobs) as pool:
        for name, r in pool.map(drive, drives):
            res[name] = r
            print(f"{name}: {json.dumps(r)}", file=sys.stderr)
    j, ds, out = replay(work, "day3-learn", "day3", store, "on", learn=True)
    refresh = j["route"]["learnt"]
    res["day3"] = {**summary(ds, out), "use": j["route"]["use"], "map": refresh}
    extents = (refresh.get("refresh") or {}).get("failed_extents_m") or []
    j, ds, out = replay(work, "day4-map", "day4", store, "off")
    res["day4"] = {**summary(ds, out, extents), "use": j["route"]["use"]}
    # Rollback to version 1: its export must be the file exported before, bit for bit.
    run(["maps", "rollback", ROUTE, v1, "--store", store], work / "runs" / "rollback.log")
    export_back = work / "v1-again.ngmap"
    run(["maps", "export", ROUTE, export_back, "--store", store], work / "runs" / "export-back.log")
    res["rollback_bit_for_bit"] = export_v1.read_bytes() == export_back.read_bytes()
    return res


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--work", type=pathlib.Path)
    ap.add_argument("--stages", default="render,learn,drive")
    ap.add_argument("--reuse", action="store_true")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--navgate", type=pathlib.Path)
    colds = ",".join(f"cold-{s:g}" for s in COLD_STARTS_S)
    ap.add_argument("--days", default=f"day1,day2,other,day3,day4,{colds}")
    args = ap.parse_args()
    global NAVGATE
    if args.navgate:
        NAVGATE = args.navgate.resolve()
    work = args.work or pathlib.Path(tempfile.mkdtemp(prefix="route-map-suite-"))
    work.mkdir(parents=True, exist_ok=True)
    stages = set(args.stages.split(","))
    days = args.days.split(",")
    out = {"work": str(work)}
    if "render" in stages:
        with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
            for day, what in pool.map(lambda d: render(work, d, args.reuse), days):
                print(f"{day}: {what}", file=sys.stderr)
    if "learn" in stages or "drive" in stages:
        out.update(stages_learn_drive(work, args.jobs))
    print(json.dumps(out))


if __name__ == "__main__":
    main()
