#!/usr/bin/env bash
# Vision-only drift of one low-level setting over several initialisation seeds.
#
#   tools/drift-seeds.sh DATASET [--seeds "1 2 3 4"] [--jobs 2] [REPLAY ARGS...]
#   tools/drift-seeds.sh runs/city-loop --slam patch_plane='"street"'
#
# A single whole-loop run is not a measurement: changing only `slam.seed` (the random
# initialisation windows) moves city-loop's drift between 2.7 and 7.3 %. This runs
# `navgate replay --loops off` (the low level alone) once per seed (two at a time by
# default) and `navgate eval` on each, prints one line per seed and, as its last line, one JSON object with the per-seed figures and the
# medians (null when every seed failed); exits 1 if any seed failed. Needs a release build
# (`cargo build --release`).
set -euo pipefail

usage() {
    echo "usage: $0 DATASET [--seeds \"1 2 3 4\"] [--jobs N] [REPLAY ARGS...]" >&2
    exit 2
}
[[ $# -ge 1 ]] || usage
dataset=$1
shift
seeds="1 2 3 4"
jobs=2
while [[ $# -gt 0 ]]; do
    case $1 in
    --seeds) seeds=${2:?--seeds needs a list}; shift 2 ;;
    --jobs) jobs=${2:?--jobs needs a number}; shift 2 ;;
    *) break ;;
    esac
done
[[ -d $dataset ]] || { echo "$0: $dataset is not a dataset folder" >&2; exit 2; }
[[ $jobs =~ ^[1-9][0-9]*$ ]] || { echo "$0: --jobs must be a positive integer" >&2; exit 2; }

root=$(cd "$(dirname "$0")/.." && pwd)
navgate=$root/target/release/navgate
[[ -x $navgate ]] || { echo "$0: $navgate missing: run cargo build --release" >&2; exit 2; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# The value of "key": NUMBER in a one-line JSON object, or null (also for a null value).
field() {
    local v
    v=$(sed -n "s/.*\"$1\":\([-0-9.eE+][-0-9.eE+]*\).*/\1/p" <<<"$2")
    echo "${v:-null}"
}

run_seed() {
    local seed=$1 out=$work/run-$1
    "$navgate" replay "$dataset" --loops off --out "$out" "${@:2}" --slam "seed=$seed" >"$out.replay" 2>&1 ||
        { echo "$seed FAILED replay: $(tail -1 "$out.replay")"; return; }
    local eval_json
    eval_json=$("$navgate" eval "$dataset" --run "$out" 2>/dev/null | tail -1) ||
        { echo "$seed FAILED eval"; return; }
    echo "$seed $(field drift_pct "$eval_json") $(field mean_error_m "$eval_json")"
}

running=0
for seed in $seeds; do
    [[ $seed =~ ^[0-9]+$ ]] || { echo "$0: seed $seed is not a non-negative integer" >&2; exit 2; }
    run_seed "$seed" "$@" >"$work/seed-$seed" &
    running=$((running + 1))
    if ((running >= jobs)); then
        wait -n
        running=$((running - 1))
    fi
done
wait

median() { sed '/^$/d; /^null$/d' | sort -g | awk '{v[NR]=$1} END {if (NR == 0) print "null"; else if (NR % 2) print v[(NR+1)/2]; else print (v[NR/2]+v[NR/2+1])/2}'; }
lines=""
for seed in $seeds; do
    line=$(cat "$work/seed-$seed")
    echo "seed $line"
    lines+="$line"$'\n'
done
ok=$(grep -v FAILED <<<"$lines" | grep . || true)
failed=$(grep -c FAILED <<<"$lines" || true)
drifts=$(awk '{print $2}' <<<"$ok")
errors=$(awk '{print $3}' <<<"$ok")
join() { paste -sd, - <<<"$1"; }
printf '{"dataset":"%s","seeds":[%s],"drift_pct":[%s],"mean_error_m":[%s],"failed":%d,"median_drift_pct":%s,"median_mean_error_m":%s}\n' \
    "$dataset" "$(join "$(awk '{print $1}' <<<"$ok")")" "$(join "$drifts")" "$(join "$errors")" \
    "$failed" "$(median <<<"$drifts")" "$(median <<<"$errors")"
((failed == 0))
