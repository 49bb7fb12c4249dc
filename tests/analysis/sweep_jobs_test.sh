#!/bin/sh
# analysis sweep --emit-jobs on real job runners (docs/analysis/cluster.md): the page's two examples
# run as written, in a scratch directory that looks like the source root: the emitted commands
# through GNU parallel, and through the Slurm array script docs/analysis/sweep-array.sh under a
# stand-in `sbatch` that runs the script once per index of --array with SLURM_ARRAY_TASK_ID set (what
# Slurm does, one task per point). Each is merged with `analysis collect` and its summary must be the
# same sweep's run directly by `analysis sweep`, point for point; the array script refuses a task
# without an index or beyond the jobs file.
# Usage: sweep_jobs_test.sh BIN_DIR SOURCE_DIR
set -u
. "$(dirname "$0")/../common/cli_test.sh"  # bin, src, work, fail(), docs_example
page=$src/docs/analysis/cluster.md
command -v parallel >/dev/null || fail "GNU parallel is not installed (scripts/setup.sh installs the Debian package 'parallel')"
mkdir -p "$work/root/build" "$work/fake" && cd "$work/root" || exit 1
ln -s "$(cd "$bin" && pwd)" build/bin
ln -s "$src/tests" tests
ln -s "$src/configs" configs
ln -s "$src/docs" docs

# The stand-in sbatch: --array=FIRST-LAST SCRIPT ARGS..., each task in turn, failing if one fails.
cat >"$work/fake/sbatch" <<'SBATCH'
#!/bin/sh
range=${1#--array=}
shift
first=${range%-*}
last=${range#*-}
i=$first
while [ "$i" -le "$last" ]; do
  SLURM_ARRAY_TASK_ID=$i SLURM_ARRAY_JOB_ID=1 sh "$@" || { echo "sbatch stand-in: task $i failed" >&2; exit 1; }
  i=$((i + 1))
done
echo "Submitted batch job 1"
SBATCH
chmod +x "$work/fake/sbatch"

for name in parallel slurm; do
  docs_example "$page" "$name" >"$work/$name.sh"
  [ "$(grep -c . "$work/$name.sh")" -ge 2 ] || fail "no '$name' example block in $page"
  PATH="$work/fake:$PATH" sh -e "$work/$name.sh" >"$work/$name.out" 2>&1 ||
    { cat "$work/$name.out"; fail "the '$name' example of $page failed"; }
  docs_example_output "$page" "$name" >"$work/$name.expected"
  while IFS= read -r line; do
    [ -z "$line" ] && continue
    grep -qxF -- "$line" "$work/$name.out" || { cat "$work/$name.out"; fail "$page shows a line the '$name' example no longer prints: $line"; }
  done <"$work/$name.expected"
done
[ -d sw-parallel ] && [ -d sw-slurm ] || fail "the examples did not write sw-parallel and sw-slurm"
points=$(wc -l <sw-parallel-jobs.txt)
[ "$points" = 6 ] || fail "--emit-jobs printed $points commands for 6 points"

# The same sweep run directly: identical summaries (the jobs ran the same replays).
"$bin/analysis" sweep --trace tests/data/ci/scene.trace --config paper --vary cache.banks=2,3 \
  --vary rdram.request_latency_ns=60,120,240 --out sw-direct --quiet >direct.out 2>&1 || fail "direct sweep: $(cat direct.out)"
for d in sw-parallel sw-slurm; do
  [ "$(ls "$d"/points/*.json | wc -l)" = 6 ] || fail "$d has not one report per point"
  cmp -s sw-direct/summary.csv "$d/summary.csv" ||
    { diff sw-direct/summary.csv "$d/summary.csv"; fail "$d/summary.csv differs from the direct sweep's"; }
  cmp -s sw-direct/summary.json "$d/summary.json" || fail "$d/summary.json differs from the direct sweep's"
done
# the points are real replays: the latency changes the cycles
[ "$(jq '[.[].metrics.cycles] | unique | length' sw-direct/summary.json)" -ge 3 ] ||
  fail "the points' cycles do not differ: $(cat sw-direct/summary.csv)"

# A resumed emit lists only what is missing: remove one report, one command comes back.
rm sw-parallel/points/cache.banks-3__rdram.request_latency_ns-240.json
"$bin/analysis" sweep --trace tests/data/ci/scene.trace --config paper --vary cache.banks=2,3 \
  --vary rdram.request_latency_ns=60,120,240 --out sw-parallel --emit-jobs >again.txt || fail "emit again"
[ "$(wc -l <again.txt)" = 1 ] && grep -q "cache.banks-3__rdram.request_latency_ns-240.json" again.txt ||
  fail "a resumed --emit-jobs does not list exactly the missing point: $(cat again.txt)"

# The array script's refusals: no index, an index beyond the jobs file.
sh docs/analysis/sweep-array.sh sw-slurm-jobs.txt >err 2>&1 && fail "the array script ran without SLURM_ARRAY_TASK_ID"
grep -q "SLURM_ARRAY_TASK_ID" err || fail "the refusal does not name SLURM_ARRAY_TASK_ID: $(cat err)"
SLURM_ARRAY_TASK_ID=6 sh docs/analysis/sweep-array.sh sw-slurm-jobs.txt >err 2>&1
[ $? = 2 ] || fail "array task 6 of 6 lines did not exit 2"
grep -q "no line 7" err || fail "the refusal does not name the line: $(cat err)"
echo "PASS"
