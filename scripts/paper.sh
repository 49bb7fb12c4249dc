#!/bin/bash
# Reproduce the paper's claims (docs/paper.md): record the paper's image data set (DESIGN §2.1, PAPER
# framing) of a 512^3 Shepp-Logan phantom in the axis-aligned, 30-degree, 45-degree and worst-case
# diagonal views, replay it through every shipped preset and the paper's no-prefetch bracket, run
# bank-bound (both criteria) and the SRAM curve, and write the claim-by-claim table between the
# GENERATED markers of docs/paper.md (plus profiles and raw reports under docs/paper/).
#
#   bash scripts/paper.sh                 the full 512^3 run (about 10-15 minutes on 2 cores)
#   VOLMEM_PAPER_N=64 VOLMEM_PAPER_OUT=/tmp/p bash scripts/paper.sh
#                                         the same on a 64^3 volume into /tmp/p (what the test runs)
# Environment: VOLMEM_BUILD_DIR (default build; must be built: bash scripts/setup.sh),
# VOLMEM_PAPER_N (volume edge, default 512), VOLMEM_PAPER_OUT (default docs/paper: the table is then
# also spliced into docs/paper.md), VOLMEM_PAPER_WORK (scratch for traces, default a temporary dir).
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${VOLMEM_BUILD_DIR:-build}/bin
N=${VOLMEM_PAPER_N:-512}
out=${VOLMEM_PAPER_OUT:-docs/paper}
work=${VOLMEM_PAPER_WORK:-$(mktemp -d)}
mkdir -p "$out" "$work"
root=$(pwd)
case $bin in /*) bin=$(realpath --relative-to="$root" "$bin") ;; esac
case $out in /*) out=$(realpath --relative-to="$root" "$out") ;; esac
for b in tracegen replay analysis; do
  [ -x "$bin/$b" ] || { echo "paper.sh: $bin/$b missing: run bash scripts/setup.sh first" >&2; exit 2; }
done
log() { echo "paper.sh: $*" >&2; }

# ---- the scene: views 0, 30, 45 degrees (paper-views) and the body diagonal (paper-diagonal) ----
vol="shepp-logan:size=$N"
for s in views diagonal; do
  [ -s "$work/$s.trace" ] && continue
  log "recording $vol, path paper-$s"
  "$bin/tracegen" record --volume "$vol" --path "paper-$s" --image "${N}x${N}" --threads 2 --quiet \
    --out "$work/$s.trace"
done

# ---- replays: every shipped preset, plus the no-prefetch bracket and the old fixed lead ----
run() {  # name config [--set ...]
  local name=$1 cfg=$2; shift 2
  for s in views diagonal; do
    [ -s "$out/reports/$name.$s.json" ] && continue
    log "replay $name on $s"
    mkdir -p "$out/reports"
    # run where the traces are, so that the committed reports name the trace relative ("views.trace"),
    # not by the scratch directory of the machine they were made on
    (cd "$work" && "$root/$bin/replay" run "$s.trace" --config "$root/$cfg" --threads 2 --quiet \
      --json "$root/$out/reports/$name.$s.json" "$@")
  done
}
for p in configs/memory/*.pbtxt; do run "$(basename "$p" .pbtxt)" "$p"; done
run paper-no-prefetch-500ns configs/memory/paper-no-prefetch.pbtxt --set prefetch.miss_restart_ns=180
run paper-no-prefetch-1us configs/memory/paper-no-prefetch.pbtxt --set prefetch.miss_restart_ns=680
run paper-fixed-lead configs/memory/paper.pbtxt --set prefetch.lead=FIXED_UNITS --set prefetch.lookahead_slices=2

# ---- where each view loses time: per-work-unit profiles of the paper design (analysis profile) ----
for s in views diagonal; do
  [ -s "$work/profile.$s.json" ] && continue
  log "replay paper --profile on $s"
  "$bin/replay" run "$work/$s.trace" --config configs/memory/paper.pbtxt --threads 2 --quiet --profile \
    --json "$work/profile.$s.json"
done
for view in 0:views:0 30:views:1 45:views:2 diagonal:diagonal:0; do
  IFS=: read -r name s k <<< "$view"
  mkdir -p "$out/profile/$name"
  "$bin/analysis" profile "$work/profile.$s.json" --frame "$k" --out "$out/profile/$name" > "$out/profile-$name.txt.tmp"
  mv "$out/profile-$name.txt.tmp" "$out/profile/$name/summary.txt"
done

# ---- bank bound (both criteria) and SRAM curve ----
bb_edge=$(( N < 128 ? N : 128 ))  # the bound in N^2 n units barely moves with N (docs/analysis/bank-bound.md); 256 takes ~12 min
for c in two-banks one-bank; do
  [ -s "$out/bank-bound-$c.json" ] && continue
  log "bank-bound N=$bb_edge --criterion $c"
  "$bin/analysis" bank-bound --volume-edge "$bb_edge" --subcube-edge 4 --criterion "$c" --threads 2 --json "$out/bank-bound-$c.json" >/dev/null
done
if [ ! -s "$out/sram/sram.json" ]; then
  log "sram N=$N"
  "$bin/analysis" sram --volume-edge "$N" --out "$out/sram" >/dev/null
fi

# ---- the table ----
# v NAME VIEW JQ: a per-frame figure of report NAME in view 0|30|45|diag
v() {
  local f k
  case $2 in 0) f=views k=0;; 30) f=views k=1;; 45) f=views k=2;; diag) f=diagonal k=0;; esac
  jq -r ".frames[$k] | $3" "$out/reports/$1.$f.json"
}
views="0 30 45 diag"
fmt() { awk -v x="$1" -v p="${2:-2}" 'BEGIN { printf "%.*f", p, x }'; }
row4() {  # label paper-figure jq-expression-producing-a-number-from-a-name-and-view-function
  local label=$1 paper=$2 fn=$3 cells=""
  for w in $views; do cells="$cells | $($fn "$w")"; done
  echo "| $label | $paper$cells |"
}
rate()    { fmt "$(v paper "$1" '(.samples|tonumber) / (.cycles|tonumber) * 200')" 0; }
fps1()    { fmt "$(v paper-1-pipeline "$1" .fps)"; }
fps2()    { fmt "$(v paper "$1" .fps)"; }
halve()   { fmt "$(awk -v a="$(v paper "$1" '.main_cache_reads|tonumber')" -v b="$(v paper-no-postcache "$1" '.main_cache_reads|tonumber')" 'BEGIN{print a/b}')"; }
nopf()    { local a b c; a=$(v paper "$1" .fps); b=$(v paper-no-prefetch "$1" .fps); c=$(v paper-no-prefetch-1us "$1" .fps)
            echo "$(fmt "$(awk -v a="$a" -v b="$b" 'BEGIN{print a/b}')")x ($(fmt "$(awk -v a="$a" -v b="$c" 'BEGIN{print a/b}')")x at 1 us)"; }
block()   { fmt "$(awk -v a="$(v paper "$1" .fps)" -v b="$(v paper-blocking "$1" .fps)" 'BEGIN{print 100*(1-b/a)}')" 1; }
segloss() { fmt "$(awk -v a="$(v paper "$1" .fps)" -v b="$(v paper-segments-128 "$1" .fps)" 'BEGIN{print 100*(1-b/a)}')" 1; }
reload()  { fmt "$(v "$2" "$1" '(.subcube_fills|tonumber) / (.subcubes_touched|tonumber)')"; }
share()   { fmt "$(v "$2" "$1" "(.stall_cycles.$3 // 0 | tonumber) / (.cycles|tonumber) * 100")" 1; }

cache_ratio=$(awk -v a="$(jq -r '.sram.cache_bits|tonumber' "$out/reports/paper.views.json")" \
                  -v b="$(jq -r '.sram.cache_bits|tonumber' "$out/reports/paper-segments-128.views.json")" 'BEGIN{printf "%.2f", a/b}')
sram_min="$(jq -r '"\(.min_n_analytic) (analytic bank) / \(.min_n_one_bank) (one-bank) / \(.min_n_simulated) (two-banks)"' "$out/sram/sram.json")"
bb() { jq -r "(if type == \"array\" then .[0] else . end) | $2" "$out/bank-bound-$1.json"; }
bb_two=$(fmt "$(bb two-banks .bound_in_units)")
bb_one=$(fmt "$(bb one-bank .bound_in_units)")
bb_view=$(bb two-banks .worst_view)

table=$(
  echo "Scene: ${N}^3 Shepp-Logan, PAPER framing (${N}x${N} samples per slice, parallel), timing fidelity;"
  echo "views 0, 30, 45 degrees (\`--path paper-views\`) and the body diagonal (\`--path paper-diagonal\`)."
  echo
  echo "| claim | paper | 0° | 30° | 45° | diagonal |"
  echo "|---|---|---:|---:|---:|---:|"
  row4 "resampling rate, M samples/s (2 pipelines at 200 MHz, paper.pbtxt)" "400 (peak)" rate
  row4 "fps, 1 pipeline (paper-1-pipeline)" "1.6 Hz" fps1
  row4 "fps, 2 pipelines + post-caches (paper)" "3.2 Hz" fps2
  row4 "main-cache reads with / without post-caches" "0.5" halve
  row4 "no prefetch: paper fps / no-prefetch fps (320 ns to stored; 1 us miss)" "~2x" nopf
  row4 "blocking cache: fps loss, % (paper-blocking)" "~12.5 (1/8)" block
  echo "| SRAM minimum over n (analysis sram, N = $N) | n = 4 | n = $sram_min | | | |"
  echo "| bank bound in N^2·n voxels (analysis bank-bound, N = $bb_edge, worst view $bb_view): one-bank / two-banks | 4 analytic, 3 simulated (one bank) | $bb_one / $bb_two | | | |"
  row4 "segments S_z = 128: fps loss, % (cache ÷ $cache_ratio)" "~9 (cache ÷ 4)" segloss
  echo
  echo "Where the time goes (paper.pbtxt; % of cycles by stall cause; fills per touched sub-cube):"
  echo
  echo "| preset | figure | 0° | 30° | 45° | diagonal |"
  echo "|---|---|---:|---:|---:|---:|"
  for p in paper paper-1-pipeline paper-no-postcache paper-no-prefetch paper-blocking paper-segments-128 paper-fixed-lead conventional-dram ddr4-3200 hbm2; do
    c1=""; c2=""; c3=""
    for w in $views; do
      c1="$c1 | $(fmt "$(v $p $w .fps)")"
      c2="$c2 | $(reload $w $p)"
      c3="$c3 | bw $(share $w $p bandwidth) bank $(share $w $p bank_wait) dem $(share $w $p demand_miss) wb $(share $w $p write_block) port $(share $w $p port_contention)"
    done
    echo "| $p | fps$c1 |"
    echo "| | fills / touched$c2 |"
    echo "| | stall %$c3 |"
  done
  echo
  echo "RDRAM channel as replayed (\`memory\` in each report): saturated random-fill throughput per channel"
  echo
  echo "| preset | sustained (config) | saturated (measured) | isolated fill, cycles | bank filling |"
  echo "|---|---:|---:|---:|---|"
  for p in configs/memory/*.pbtxt; do
    n=$(basename "$p" .pbtxt); r="$out/reports/$n.views.json"
    echo "| $n | $(jq -r '.config.rdram.sustained_bandwidth_mbs // 480' "$r") | $(fmt "$(jq -r '.memory.saturated_bandwidth_mbs' "$r")" 1) | $(jq -r '.memory.isolated_fill_cycles' "$r") | $(jq -r '.memory.bank_filling' "$r") |"
  done
)
printf '%s\n' "$table" > "$out/table.md.tmp" && mv "$out/table.md.tmp" "$out/table.md"
if [ "$out" = docs/paper ] && [ -f docs/paper.md ]; then
  awk -v tf="$out/table.md" '
    /<!-- BEGIN GENERATED: scripts\/paper.sh -->/ { print; while ((getline l < tf) > 0) print l; skip = 1; next }
    /<!-- END GENERATED -->/ { skip = 0 }
    !skip { print }' docs/paper.md > docs/paper.md.tmp && mv docs/paper.md.tmp docs/paper.md
fi
log "table: $out/table.md"
