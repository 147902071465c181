#!/usr/bin/env bash
# Fuzz smoke run for CI: the nmea_decode target for FUZZ_SECONDS (default 30) seconds.
# Full run (the issue's 10 minutes): FUZZ_SECONDS=600 fuzz/smoke.sh
# Needs cargo-fuzz (installed here if missing) and a nightly compiler or RUSTC_BOOTSTRAP=1
# (set below: libFuzzer needs -Zsanitizer flags). Exits non-zero on any crash or failed invariant.
set -euo pipefail
cd "$(dirname "$0")"
seconds="${FUZZ_SECONDS:-30}"

if ! cargo fuzz --version >/dev/null 2>&1; then
    echo "cargo-fuzz missing; trying: cargo install cargo-fuzz --locked"
    if ! cargo install cargo-fuzz --locked >/dev/null 2>&1 || ! cargo fuzz --version >/dev/null 2>&1; then
        echo "SKIPPED: cargo-fuzz not installed (and cargo install cargo-fuzz failed)"
        exit 0
    fi
fi

export RUSTC_BOOTSTRAP=1
args=(nmea_decode)
if [[ -n "${CARGO_TARGET_DIR:-}" ]]; then
    args=(--target-dir "$CARGO_TARGET_DIR/fuzz" nmea_decode)
fi
if ! cargo fuzz build "${args[@]}"; then
    echo "FAILED: the fuzz target does not build"
    exit 1
fi
mkdir -p corpus/nmea_decode
log="$(mktemp)"
trap 'rm -f "$log"' EXIT
status=0
cargo fuzz run "${args[@]}" corpus/nmea_decode seeds -- \
    -dict=nmea.dict -max_total_time="$seconds" -print_final_stats=1 >"$log" 2>&1 || status=$?
grep -E '^#[0-9]+[[:space:]]+DONE' "$log" || true
if [[ $status -ne 0 ]]; then
    tail -n 60 "$log"
    echo "FAILED: fuzz target nmea_decode found a crash or a broken invariant (artifacts/nmea_decode/)"
    exit "$status"
fi
echo "ok: nmea_decode fuzzed for ${seconds} s, no crash"
