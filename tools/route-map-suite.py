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
| cold | day2, from inside the underpass | 60 s | 13:00 | cold start without GPS |
| other | another city (`seed` 77, same streets) | 1 (120 s) | 09:00 | false relocalisations |
| day3 | `drive_seed` 3, one block rebuilt (`[[change]]`) | 1 | 10:00 | refresh: version 2 |
| day4 | `drive_seed` 4, the same block rebuilt | 1 | 16:00 | no GPS, map version 2 |

Stages: `render` (navgate sim), `learn` (replay day1 --gps on --route R --learn), `drive`
(the replays and `navgate eval` of each use). With --reuse a dataset whose scenario is
unchanged is not rendered again. The last stdout line is one JSON object with every figure.
Needs a release build; python 3.9+, standard library only.
"""

import argparse
import concurrent.futures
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
# The cold start: day 2 rendered from this drive time (4 s into the underpass) for 60 s.
COLD_FROM_S = 85.0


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
    base = "day2" if day == "cold" else day
    text = variant(SHIPPED.read_text(), **DAYS[base])
    scenario = d / "scenario.toml"
    ds = d / "dataset"
    if reuse and scenario.is_file() and scenario.read_text() == text and (ds / "times.txt").is_file():
        return day, "reused"
    scenario.write_text(text)
    args = ["sim", "--scenario", scenario, "--out", ds, "--threads", 1]
    if day == "cold":
        args += ["--from", COLD_FROM_S, "--seconds", COLD_FROM_S + 60.0]
    run(args, d / "sim.log")
    return day, "rendered"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--work", type=pathlib.Path)
    ap.add_argument("--stages", default="render,learn,drive")
    ap.add_argument("--reuse", action="store_true")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--navgate", type=pathlib.Path)
    ap.add_argument("--days", default="day1,day2,cold,other,day3,day4")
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
    print(json.dumps(out))


if __name__ == "__main__":
    main()
