#!/bin/bash
# Runs scripts/paper.sh at N = 32 and checks the table it writes: 9 claim rows, each with a number
# for every view it covers; the paper preset loads each touched sub-cube about once (bank-space lead)
# and its channel sustains the configured 480 MB/s.
set -euo pipefail
build=$1 src=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cd "$src"
VOLMEM_BUILD_DIR=$build VOLMEM_PAPER_N=32 VOLMEM_PAPER_OUT=$tmp/out VOLMEM_PAPER_WORK=$tmp/work bash scripts/paper.sh 2> "$tmp/log" ||
  { cat "$tmp/log"; exit 1; }
t=$tmp/out/table.md
fail() { echo "paper_script_test: $*"; cat "$t"; exit 1; }
claims=$(grep -c '^| \(resampling\|fps, \|main-cache\|no prefetch\|blocking\|SRAM minimum\|bank bound\|segments\)' "$t")
[ "$claims" = 9 ] || fail "expected 9 claim rows, found $claims"
for label in 'resampling rate' 'fps, 1 pipeline' 'fps, 2 pipelines' 'main-cache reads' 'blocking cache' 'segments S_z'; do
  row=$(grep "^| $label" "$t")
  n=$(printf '%s\n' "$row" | awk -F'|' '{ c = 0; for (i = 4; i <= 7; ++i) if ($i ~ /^ *[0-9.]+ *$/) ++c; print c }')
  [ "$n" = 4 ] || fail "row '$label' has $n numeric view cells: $row"
done
reload=$(awk -F'|' '/^\| paper \| fps/ { getline; print $4 }' "$t" | tr -d ' ')
awk -v r="$reload" 'BEGIN { exit !(r >= 1 && r <= 1.1) }' || fail "paper fills per touched sub-cube at 0 degrees is $reload"
sat=$(awk -F'|' '/^RDRAM channel/ { ch = 1 } ch && $2 ~ /^ paper $/ { print $4 }' "$t" | tr -d ' ')
awk -v s="$sat" 'BEGIN { exit !(s >= 475.2 && s <= 484.8) }' || fail "paper channel saturates at $sat MB/s, not 480"
echo "paper_script_test: ok (fills/touched $reload, channel $sat MB/s)"
