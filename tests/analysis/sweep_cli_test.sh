#!/bin/sh
# analysis sweep through the CLI: prints a table of the points and plots the frame rate and the stall
# causes against each varied field (PNG, scripts with relative names); a second sweep into the same
# directory with another memory config (the issue's paper -> hbm2) is refused with exit 2 naming the
# point and what differs, and --force replays it; collect prints the same table.
# Usage: sweep_cli_test.sh BIN_DIR SOURCE_DIR
set -u
. "$(dirname "$0")/../common/cli_test.sh"  # bin, src, work, fail()
trace=$src/tests/data/ci/scene.trace
cd "$work" || exit 1
sweep() {  # config, extra args...
  cfg=$1
  shift
  "$bin/analysis" sweep --trace "$trace" --config "$src/configs/memory/$cfg.pbtxt" --vary cache.banks=2,3 \
    --vary prefetch.mode=NONE,GEOMETRIC --out sw --quiet "$@" >out 2>err
}
sweep paper || fail "sweep: $(cat err)"
head_line=$(grep "^cache.banks" out) || fail "no table header in the sweep's output: $(cat out)"
for col in prefetch.mode fps "frame ms" cycles "demand_miss %" "port_contention %" hazards; do
  echo "$head_line" | grep -q "$col" || fail "table header lacks '$col': $head_line"
done
[ "$(grep -c "^[23] .*\(NONE\|GEOMETRIC\)" out)" = 4 ] || fail "the table does not have one row per point: $(cat out)"
for f in fps_vs_cache_banks stalls_vs_cache_banks fps_vs_prefetch_mode stalls_vs_prefetch_mode; do
  [ -s "sw/$f.png" ] || fail "no sw/$f.png"
  [ -s "sw/$f.csv" ] || fail "no sw/$f.csv"
  grep -q "$work" "sw/$f.gp" && fail "sw/$f.gp names the absolute path of the run"
  grep -q "set output '$f.png'" "sw/$f.gp" || fail "sw/$f.gp does not name $f.png"
done
grep -q "plots in sw: fps_vs_cache_banks.png" out || fail "the sweep does not name its plots: $(cat out)"
# the fps plot has one series per value of the other field, the stall plot every cause
grep -q "title 'prefetch.mode=GEOMETRIC'" sw/fps_vs_cache_banks.gp || fail "no series per prefetch mode"
grep -q "title 'port contention'" sw/stalls_vs_cache_banks.gp || fail "no port-contention line"
fps_paper=$(jq -r '.[0].metrics.fps' sw/summary.json)

# the same sweep with another config into the same directory: refused, nothing replayed
sweep hbm2
rc=$?
[ $rc = 2 ] || fail "a sweep over points made with another config exited $rc: $(cat err)"
grep -q "made with other inputs" err || fail "the refusal does not say why: $(cat err)"
grep -q "cache.banks-2__prefetch.mode-NONE: another memory config (paper" err || fail "the refusal does not name the point and config: $(cat err)"
[ "$(jq -r '.[0].metrics.fps' sw/summary.json)" = "$fps_paper" ] || fail "a refused sweep changed summary.json"
sweep hbm2 --force || fail "sweep --force: $(cat err)"
[ "$(jq -r '.[0].metrics.fps' sw/summary.json)" != "$fps_paper" ] || fail "--force left paper's figures in summary.json"
jq -e '.config.name == "hbm2"' sw/points/cache.banks-2__prefetch.mode-NONE.json >/dev/null ||
  fail "the point was not replayed with hbm2"

"$bin/analysis" collect sw >out 2>err || fail "collect: $(cat err)"
grep -q "^cache.banks" out || fail "collect prints no table: $(cat out)"
echo "sweep cli: ok"
