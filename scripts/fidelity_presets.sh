#!/bin/bash
# The fast levels against `timing` for every shipped memory preset on scenes that differ from the
# tests' (issue 13 item 3; MODEL.md §8.1 states the bounds these figures support): one
# `analysis fidelity --levels timing,subcube,analytic` study per (scene, preset), summarised in
# docs/fidelity/presets.tsv (one row per scene, preset and fast level: CPU ms per frame, cycles error and
# each stall cause's error, both in % of timing's cycles) and docs/fidelity/presets.md (the table).
#   scripts/fidelity_presets.sh [BUILD_DIR] [TRACE_DIR] [THREADS]
# TRACE_DIR (default: the scratch directory scripts/fidelity_docs.sh uses) keeps the recorded traces;
# a trace is recorded only if missing. Costs about half an hour of CPU (the 512^3 scene's timing level
# for nine presets is most of it).
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
traces=${2:-${TMPDIR:-/tmp}/volmem-fidelity-traces}
threads=${3:-2}
out=docs/fidelity
mkdir -p "$traces" "$out"
bin=$build/bin
brain=/usr/share/doc/libvolpack1-dev/examples/brainsmall.den
# name | tracegen record arguments
scenes=(
  "sl128-orbit|--volume shepp-logan:size=128 --path orbit:frames=8,elevation=20 --image 256x256"
  "ml128-walk|--volume marschner-lobb:size=128 --path walkthrough:frames=2 --image 256x256"
  "paper128|--volume shepp-logan:size=128 --path paper --image 128x128"
  "brain-orbit|--volume file:$brain --path orbit:frames=4 --image 256x256"
  "ml256-fly|--volume marschner-lobb:size=256 --path flythrough:frames=2 --image 256x256"
  "paper512|--volume shepp-logan:size=512 --path paper --image 512x512"
)
presets=()
for f in configs/memory/*.pbtxt; do presets+=("$(basename "$f" .pbtxt)"); done
tsv=$out/presets.tsv
printf 'scene\tpreset\tlevel\tcpu_ms_per_frame\ttiming_cpu_ms_per_frame\tcycles_err_pct\tdemand_miss_err_pct\tbank_wait_err_pct\twrite_block_err_pct\tbandwidth_err_pct\tport_contention_err_pct\n' >"$tsv"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for entry in "${scenes[@]}"; do
  IFS='|' read -r name args <<<"$entry"
  trace=$traces/$name.trace
  if [ ! -s "$trace" ]; then
    # shellcheck disable=SC2086
    "$bin/tracegen" record $args --threads "$threads" --quiet --out "$trace"
  fi
  for preset in "${presets[@]}"; do
    "$bin/analysis" fidelity "$trace" --config "configs/memory/$preset.pbtxt" --threads "$threads" \
      --levels timing,subcube,analytic --json "$tmp/study.json" --quiet
    jq -r --arg s "$name" --arg p "$preset" '
      (.levels[] | select(.fidelity == "timing") | .cpu_ms_per_frame) as $t |
      .levels[] | select(.fidelity != "timing") |
      [$s, $p, .fidelity, .cpu_ms_per_frame, $t, .cycles_error_pct,
       .stall_error_pct_of_cycles.demand_miss, .stall_error_pct_of_cycles.bank_wait,
       .stall_error_pct_of_cycles.write_block, .stall_error_pct_of_cycles.bandwidth,
       .stall_error_pct_of_cycles.port_contention] | @tsv' "$tmp/study.json" >>"$tsv"
    echo "$name $preset done" >&2
  done
done
# The Markdown table: one row per (scene, preset, level); the worst row per level last.
{
  echo "| scene | preset | level | CPU ms/frame | timing CPU ms/frame | speed-up | cycles err % | demand_miss | bank_wait | write_block | bandwidth | port_contention |"
  echo "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
  tail -n +2 "$tsv" | awk -F'\t' '{ printf "| %s | %s | %s | %.3g | %.4g | %.3gx | %+.2f | %+.2f | %+.2f | %+.2f | %+.2f | %+.2f |\n", $1, $2, $3, $4, $5, ($4 > 0 ? $5 / $4 : 0), $6, $7, $8, $9, $10, $11 }'
  echo
  echo "Largest absolute error per level and cause over every scene and preset (% of timing's cycles):"
  echo
  echo "| level | cycles | demand_miss | bank_wait | write_block | bandwidth | port_contention |"
  echo "|---|---:|---:|---:|---:|---:|---:|"
  tail -n +2 "$tsv" | awk -F'\t' 'function a(x) { return x < 0 ? -x : x }
    { for (i = 6; i <= 11; ++i) if (a($i) > m[$3, i]) m[$3, i] = a($i); lv[$3] = 1 }
    END { for (l in lv) printf "| %s | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f |\n", l, m[l,6], m[l,7], m[l,8], m[l,9], m[l,10], m[l,11] }' | sort
} >"$out/presets.md"
echo "wrote $tsv and $out/presets.md" >&2
