#!/bin/bash
# Tidy-step check (no behaviour change): run the same jobs with two builds' tools and compare every
# output byte for byte. Usage: scripts/same-output.sh OLD_BIN_DIR NEW_BIN_DIR [WORK_DIR]
# Jobs: the default scene recorded (trace + image) and replayed in data mode (report + images),
# the CI trace replayed at data and timing fidelity, tracegen export of the CI trace, an
# analysis sweep over two cache sizes, and the sram table. Exit 0 when all match.
set -euo pipefail
old=$(cd "$1" && pwd); new=$(cd "$2" && pwd)
work=${3:-$(mktemp -d)}
root=$(cd "$(dirname "$0")/.." && pwd)
run_jobs() {
  local bin=$1 out=$2
  mkdir -p "$out"; cd "$out"
  "$bin/tracegen" record --default-scene --out default.trace --png-dir png >/dev/null
  "$bin/tracegen" info default.trace > info.txt
  "$bin/replay" run default.trace --config "$root/configs/memory/paper.pbtxt" --fidelity data \
    --image-dir images --report data.json > data.txt
  for f in timing subcube analytic; do
    "$bin/replay" run "$root/tests/data/ci/scene.trace" --config "$root/configs/memory/paper.pbtxt" \
      --fidelity $f --report ci-$f.json > ci-$f.txt
  done
  "$bin/tracegen" export "$root/tests/data/ci/scene.trace" --format din --out ci.din >/dev/null
  "$bin/analysis" sweep --trace "$root/tests/data/ci/scene.trace" --config "$root/configs/memory/paper.pbtxt" \
    --vary cache.banks=2,3 --jobs 1 --quiet --out sweep > sweep.txt
  "$bin/analysis" sram --volume-edge 64 --n 4 8 --max-subcubes-per-axis 8 --out sram > sram.txt
}
(run_jobs "$old" "$work/old")
(run_jobs "$new" "$work/new")
# Reports name the tool binary and the work directory and measure the replay's own wall time;
# compare with those paths neutralised and the wall-time lines left out.
neutral() {
  sed -e "s#$1#W#g" -e "s#$2#B#g" -e '/"wall_seconds"\|"samples_per_second"\|^replay speed:/d' "$3"
}
status=0
while IFS= read -r -d '' f; do
  rel=${f#"$work/old/"}
  if ! cmp -s <(neutral "$work/old" "$old" "$f") \
              <(neutral "$work/new" "$new" "$work/new/$rel"); then
    echo "differs: $rel"; status=1
  fi
done < <(find "$work/old" -type f -print0)
n_old=$(find "$work/old" -type f | wc -l); n_new=$(find "$work/new" -type f | wc -l)
[ "$n_old" = "$n_new" ] || { echo "file count differs: $n_old vs $n_new"; status=1; }
[ $status = 0 ] && echo "same-output: $n_old files identical ($work)"
exit $status
