#!/bin/bash
# The fast levels against `timing` for every shipped memory preset on scenes that differ from the
# tests' (issue 13 item 3; MODEL.md §8.1 states the bounds these figures support). Per (scene, preset)
# it replays each level with `replay run --fidelity L --json` under /usr/bin/time and writes
# docs/fidelity/presets.tsv (one row per scene, preset and fast level: process CPU ms per frame, trace
# opening and checks included (/usr/bin/time: 10 ms resolution), for the level and for timing; cycles error and each stall cause's
# error, both in % of timing's cycles) and docs/fidelity/presets.md (the table and the worst case per
# level and cause).
#   scripts/fidelity_presets.sh [BUILD_DIR] [TRACE_DIR] [THREADS]
#   scripts/fidelity_presets.sh --table-only   (presets.md again from presets.tsv, nothing replayed)
# TRACE_DIR (default: the scratch directory scripts/fidelity_docs.sh uses) keeps the recorded traces
# and each timing report (<scene>.<preset>.timing.json, .cpu, and .key: the size and modification time
# of the trace it was replayed from): a trace is recorded only if missing, and timing replayed only if
# its report is missing or its key is not the trace's (the trace was recorded again), so after a change
# to a fast level only the fast levels run again (delete the .timing.* files after a change to the
# timing level). A full run costs about half an hour of CPU, most of it the 512^3 scene's timing level
# for nine presets. A process CPU reading of 0 is below GNU time's 10 ms resolution: the table shows
# it as "< 10" (and the speed-up as a lower bound).
set -euo pipefail
cd "$(dirname "$0")/.."
table_only=false
if [ "${1:-}" = --table-only ]; then
  table_only=true
  shift
fi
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
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# replay LEVEL TRACE CONFIG JSON CPU_FILE: one replay; its process CPU seconds (user + sys) into CPU_FILE
replay_level() {
  /usr/bin/time -f '%U %S' -o "$tmp/time" "$bin/replay" run "$2" --config "$3" --fidelity "$1" \
    --threads "$threads" --json "$4" >/dev/null 2>"$tmp/stderr" || { cat "$tmp/stderr" >&2; return 1; }
  awk '{ print $1 + $2 }' "$tmp/time" >"$5"
}
tsv=$out/presets.tsv
# trace_key TRACE: what identifies the recording a cached timing report was replayed from
trace_key() { stat -c '%s %Y' "$1"; }
if ! $table_only; then
printf 'scene\tpreset\tlevel\tcpu_ms_per_frame\ttiming_cpu_ms_per_frame\tcycles_err_pct\tdemand_miss_err_pct\tbank_wait_err_pct\twrite_block_err_pct\tbandwidth_err_pct\tport_contention_err_pct\n' >"$tsv"
for entry in "${scenes[@]}"; do
  IFS='|' read -r name args <<<"$entry"
  trace=$traces/$name.trace
  if [ ! -s "$trace" ]; then
    # shellcheck disable=SC2086
    "$bin/tracegen" record $args --threads "$threads" --quiet --out "$trace"
  fi
  for preset in "${presets[@]}"; do
    config=configs/memory/$preset.pbtxt
    ref=$traces/$name.$preset.timing
    key=$(trace_key "$trace")
    if ! { [ -s "$ref.json" ] && [ -s "$ref.cpu" ] && [ "$(cat "$ref.key" 2>/dev/null)" = "$key" ]; }; then
      rm -f "$ref.key"  # written last: an interrupted replay leaves no valid cache behind
      replay_level timing "$trace" "$config" "$ref.json" "$ref.cpu"
      echo "$key" >"$ref.key"
    fi
    for level in subcube analytic; do
      replay_level "$level" "$trace" "$config" "$tmp/$level.json" "$tmp/$level.cpu"
      jq -r --arg s "$name" --arg p "$preset" --arg l "$level" \
         --argjson cpu "$(cat "$tmp/$level.cpu")" --argjson tcpu "$(cat "$ref.cpu")" \
         --slurpfile t "$ref.json" '
        ($t[0].totals) as $r | .totals as $x | ($r.cycles) as $c | (.frame_count) as $f |
        def err(a; b): 100 * ((a // 0) - (b // 0)) / $c;
        [$s, $p, $l, 1000 * $cpu / $f, 1000 * $tcpu / $f, err($x.cycles; $r.cycles),
         err($x.stall_cycles.demand_miss; $r.stall_cycles.demand_miss),
         err($x.stall_cycles.bank_wait; $r.stall_cycles.bank_wait),
         err($x.stall_cycles.write_block; $r.stall_cycles.write_block),
         err($x.stall_cycles.bandwidth; $r.stall_cycles.bandwidth),
         err($x.stall_cycles.port_contention; $r.stall_cycles.port_contention)] | @tsv' "$tmp/$level.json" >>"$tsv"
    done
    echo "$name $preset done" >&2
  done
done
fi
# The Markdown table: one row per (scene, preset, level), then the worst case per level and cause.
{
  echo "| scene | preset | level | CPU ms/frame | timing CPU ms/frame | speed-up | cycles err % | demand_miss | bank_wait | write_block | bandwidth | port_contention |"
  echo "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
  # a 0 CPU reading is below /usr/bin/time's 10 ms: "< 10" ms, and the speed-up at least timing / 10
  tail -n +2 "$tsv" | awk -F'\t' '{
    cpu = $4 > 0 ? sprintf("%.3g", $4) : "< 10"; speed = $4 > 0 ? sprintf("%.3gx", $5 / $4) : sprintf("> %.3gx", $5 / 10)
    printf "| %s | %s | %s | %s | %.4g | %s | %+.2f | %+.2f | %+.2f | %+.2f | %+.2f | %+.2f |\n", $1, $2, $3, cpu, $5, speed, $6, $7, $8, $9, $10, $11 }'
  echo
  echo "Largest absolute error per level and cause over every scene and preset (% of timing's cycles), and the CPU time per frame:"
  echo
  echo "| level | cycles | demand_miss | bank_wait | write_block | bandwidth | port_contention | CPU ms/frame (median / max) | speed-up over timing (min / median) |"
  echo "|---|---:|---:|---:|---:|---:|---:|---:|---:|"
  for level in subcube analytic; do
    tail -n +2 "$tsv" | awk -F'\t' -v l="$level" 'function a(x) { return x < 0 ? -x : x }
      $3 == l { for (i = 6; i <= 11; ++i) if (a($i) > m[i]) m[i] = a($i); print $4, $5 / ($4 > 0 ? $4 : 10) > "/dev/stderr" }
      END { printf "| %s | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f |", l, m[6], m[7], m[8], m[9], m[10], m[11] }' 2>"$tmp/times"
    cpu_med=$(cut -d' ' -f1 "$tmp/times" | sort -g | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }')
    cpu_max=$(cut -d' ' -f1 "$tmp/times" | sort -g | tail -1)
    sp_min=$(cut -d' ' -f2 "$tmp/times" | sort -g | head -1)
    sp_med=$(cut -d' ' -f2 "$tmp/times" | sort -g | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }')
    ms() { if awk -v x="$1" 'BEGIN { exit !(x > 0) }'; then printf '%.3g' "$1"; else printf '< 10'; fi; }
    printf ' %s / %s | %.3gx / %.3gx |\n' "$(ms "$cpu_med")" "$(ms "$cpu_max")" "$sp_min" "$sp_med"
  done
} >"$out/presets.md"
if $table_only; then echo "wrote $out/presets.md" >&2; else echo "wrote $tsv and $out/presets.md" >&2; fi
