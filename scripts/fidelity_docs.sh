#!/bin/bash
# Regenerates the measurements of docs/fidelity.md: one `analysis fidelity` study per scene (JSON and
# Markdown tables in docs/fidelity/), then docs/fidelity/pareto.png, CPU time per frame against the
# largest error (cycles or a stall cause, % of timing's cycles) for every level and scene (gnuplot).
#   scripts/fidelity_docs.sh [BUILD_DIR] [TRACE_DIR]
# TRACE_DIR (default: a directory of scratch traces) keeps the recorded traces for reuse; a trace is
# recorded only if missing. Costs a few CPU minutes (the 512^3 scene's timing level is most of it).
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
traces=${2:-${TMPDIR:-/tmp}/volmem-fidelity-traces}
out=docs/fidelity
mkdir -p "$traces" "$out"
bin=$build/bin
# name | tracegen record arguments | levels (the first is the reference)
scenes=(
  "ci-scene|COPY tests/data/ci/scene.trace|data,timing,subcube,analytic"
  "sl128-orbit|--volume shepp-logan:size=128 --path orbit:frames=8,elevation=20 --image 256x256|data,timing,subcube,analytic"
  "ml128-walk|--volume marschner-lobb:size=128 --path walkthrough:frames=2 --image 256x256|timing,subcube,analytic"
  "paper128|--volume shepp-logan:size=128 --path paper --image 128x128|timing,subcube,analytic"
  "ml256-fly|--volume marschner-lobb:size=256 --path flythrough:frames=2 --image 256x256|timing,subcube,analytic"
  "paper512|--volume shepp-logan:size=512 --path paper --image 512x512|timing,subcube,analytic"
)
echo "# scene level cpu_ms_per_frame max_error_pct cycles_error_pct" >"$out/pareto.dat"
for entry in "${scenes[@]}"; do
  IFS='|' read -r name args levels <<<"$entry"
  trace=$traces/$name.trace
  if [ ! -s "$trace" ]; then
    if [[ $args == COPY* ]]; then cp "${args#COPY }" "$trace"
    else
      # shellcheck disable=SC2086
      "$bin/tracegen" record $args --threads 2 --quiet --out "$trace"
    fi
  fi
  "$bin/analysis" fidelity "$trace" --config paper --threads 2 --levels "$levels" \
    --json "$out/$name.json" --markdown "$out/$name.md" --quiet
  jq -r --arg s "$name" '.levels[] | "\($s) \(.fidelity) \(.cpu_ms_per_frame) \(.max_error_pct) \(.cycles_error_pct)"' \
    "$out/$name.json" >>"$out/pareto.dat"
done
cat >"$out/pareto.gp" <<'GP'
# CPU time per frame against the largest error per level (scripts/fidelity_docs.sh; data: pareto.dat)
set terminal pngcairo size 900,560 noenhanced
set output 'pareto.png'
set grid
set key outside right top
set logscale x
set logscale y
set xlabel 'CPU time per frame (ms, log)'
set ylabel 'largest error vs reference (% of cycles, log; 0 shown at 0.001)'
set title 'fidelity levels: time per frame against error, paper preset, one point per scene'
lo(x) = x < 0.001 ? 0.001 : x
plot for [lvl in "data timing subcube analytic"] 'pareto.dat' \
     using (strcol(2) eq lvl ? $3 : NaN):(lo($4)) with points pointsize 1.6 title lvl, \
     'pareto.dat' using 3:(lo($4)):1 with labels offset 0,0.9 font ',7' notitle
GP
(cd "$out" && gnuplot pareto.gp)
echo "wrote $out/pareto.png, $out/pareto.dat and one study per scene in $out/"
