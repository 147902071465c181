#!/usr/bin/env bash
# Fuzz smoke run for CI: each target for FUZZ_SECONDS (default 30) seconds: nmea_decode (seeds/,
# nmea.dict) and map_import (map_seeds/: a small route map file and its raw payload).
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
target_dir=()
if [[ -n "${CARGO_TARGET_DIR:-}" ]]; then
    target_dir=(--target-dir "$CARGO_TARGET_DIR/fuzz")
fi
log="$(mktemp)"
trap 'rm -f "$log"' EXIT

# fuzz TARGET SEED_DIR [libFuzzer flags...]
fuzz() {
    local target="$1" seeds="$2"
    shift 2
    if ! cargo fuzz build "${target_dir[@]}" "$target"; then
        echo "FAILED: the fuzz target $target does not build"
        exit 1
    fi
    mkdir -p "corpus/$target"
    local status=0
    cargo fuzz run "${target_dir[@]}" "$target" "corpus/$target" "$seeds" -- \
        "$@" -max_total_time="$seconds" -print_final_stats=1 >"$log" 2>&1 || status=$?
    grep -E '^#[0-9]+[[:space:]]+DONE' "$log" || true
    if [[ $status -ne 0 ]]; then
        tail -n 60 "$log"
        echo "FAILED: fuzz target $target found a crash or a broken invariant (artifacts/$target/)"
        exit "$status"
    fi
    echo "ok: $target fuzzed for ${seconds} s, no crash"
}

fuzz nmea_decode seeds -dict=nmea.dict
fuzz map_import map_seeds
