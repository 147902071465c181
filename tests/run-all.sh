#!/usr/bin/env bash
# Everything the project tests, on a clean Debian with Rust: installs the system packages the
# tests need (when root and missing), then runs the Rust suites and the short fuzz smoke.
set -euo pipefail
cd "$(dirname "$0")/.."

need_pkgs=()
command -v gpsd >/dev/null 2>&1 || need_pkgs+=(gpsd)
command -v gpspipe >/dev/null 2>&1 || need_pkgs+=(gpsd-clients)
command -v socat >/dev/null 2>&1 || need_pkgs+=(socat)
command -v shellcheck >/dev/null 2>&1 || need_pkgs+=(shellcheck)
command -v systemd-analyze >/dev/null 2>&1 || need_pkgs+=(systemd)
command -v python3 >/dev/null 2>&1 || need_pkgs+=(python3)
if [ ${#need_pkgs[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ]; then
    echo "== installing ${need_pkgs[*]}"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${need_pkgs[@]}"
  else
    echo "== not root: cannot install ${need_pkgs[*]}; the tests that need them will say SKIPPED"
  fi
fi
# The packaged gpsd service would hold the port and devices the tests use.
if command -v systemctl >/dev/null 2>&1; then
  systemctl stop gpsd.socket gpsd.service >/dev/null 2>&1 || true
fi

[ -d ../shared/data ] || echo "== ../shared/data not present: the tests that read it will say SKIPPED"

echo "== cargo fmt --check"
cargo fmt --check
echo "== folders tell the truth: no #[path] in src"
if grep -rn '#\[path' src; then
  echo "src: #[path] attributes (modules must live where their names say)"
  exit 1
fi
echo "== dependencies point inward: no core module imports the edge"
# Core: slam nmea geo camera vision sim gateway time drive maps (its store reads SQLite and imports
# no edge module), rng.rs and all of eval (eval's file
# part, reading a run's CSVs and writing the report, takes paths but imports no edge module).
# Edge: sensors outputs pipeline cli serial, and config's file reading: `Config::load` is the
# one function that reads a file; config's value types (and the pure `Config::default_config`)
# are fine in the core. Also: outputs imports neither sensors nor eval.
core_src=(src/slam src/nmea src/geo src/camera src/vision src/sim src/gateway src/time src/drive
  src/rng.rs src/eval src/maps)
edge_use='crate::(sensors|outputs|pipeline|cli|serial)\b|crate::\{[^}]*\b(sensors|outputs|pipeline|cli|serial)\b|\bConfig::load\b'
if grep -rnE "$edge_use" "${core_src[@]}"; then
  echo "core modules above import the edge (sensors, outputs, pipeline, cli, serial, Config::load)"
  exit 1
fi
if grep -rnE 'crate::(sensors|eval)\b|crate::\{[^}]*\b(sensors|eval)\b' src/outputs; then
  echo "src/outputs above imports sensors or eval (shared values live in drive, serial helpers in serial)"
  exit 1
fi
echo "== cargo clippy"
cargo clippy --release --all-targets -- -D warnings
echo "== cargo doc (broken or private links are errors)"
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --quiet
echo "== cargo test --release"
cargo test --release -- --test-threads 2

echo "== CLI: nmea check over the shared receiver logs"
if [ -d ../shared/data/nmea_gpsd/logs ]; then
  cargo run --release --quiet -- nmea check ../shared/data/nmea_gpsd/logs/*.log | tail -n 1
else
  echo "SKIPPED: ../shared/data/nmea_gpsd/logs not present"
fi

echo "== tools: shellcheck, drift over seeds on a 20 s rendered drive"
if command -v shellcheck >/dev/null 2>&1; then
  shellcheck tools/*.sh tests/run-all.sh systemd/usb-gadget.sh
else
  echo "SKIPPED: shellcheck not installed"
fi
seeds_ds=$(mktemp -d)
cargo run --release --quiet -- sim --scenario city-loop --seconds 20 --out "$seeds_ds/ds" | tail -n 1
seeds_json=$(tools/drift-seeds.sh "$seeds_ds/ds" --seeds "1 2" | tail -n 1)
echo "$seeds_json"
rm -rf "$seeds_ds"
case $seeds_json in
  *'"failed":0,"median_drift_pct":'[0-9]*) ;;
  *) echo "tools/drift-seeds.sh: no median drift"; exit 1 ;;
esac

echo "== fusion suite: 3 scenarios of 60 s (the whole suite: docs/fusion-suite.md)"
# (The table goes to a file: opening /dev/stderr would truncate a log that stderr goes to.)
suite_table=$(mktemp)
suite_json=$(tools/fusion-suite.py --scenarios city-loop,canyon --seconds 60 --random 1 \
  --minutes 1 --jobs 2 --table "$suite_table" | tail -n 1)
cat "$suite_table"
rm -f "$suite_table"
echo "$suite_json"
python3 -c '
import json, sys
s = json.loads(sys.argv[1])
if len(s["scenarios"]) != 3:
    sys.exit("fusion suite: %d of 3 scenarios ran: %s" % (len(s["scenarios"]), s["failures"]))
# The random drive (seed 1, a receiver with a 2.6 m bias of 214 s) misses the per-scenario
# criteria by 2-60 % (docs/fusion-suite.md, issue 18): reported, not failed; the shipped ones
# and the exits must hold.
random = [f for f in s["failures"] if f.startswith("random-")]
for f in random:
    print("fusion suite, known: " + f)
hard = [f for f in s["failures"] if f not in random]
if hard:
    sys.exit("fusion suite: " + "; ".join(hard))
' "$suite_json"

echo "== fuzz smoke"
if [ -x fuzz/smoke.sh ]; then
  fuzz/smoke.sh
else
  echo "SKIPPED: fuzz/smoke.sh not present"
fi
echo "== all suites passed"
