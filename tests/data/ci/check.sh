#!/bin/sh
# The CI gate of docs/ci-example.md: replay the committed trace through the paper's memory design and
# compare with the committed baseline report. Exit 0: within tolerance; 1: slower or wrong (the
# regressed metrics are named); 2: bad input. Run from the project root:
#   sh tests/data/ci/check.sh [BIN_DIR] [--set FIELD=VALUE ...]
set -u
bin=${1:-build/bin}
[ $# -gt 0 ] && shift
out=${CI_OUT:-$(mktemp -d)}
"$bin/replay" run tests/data/ci/scene.trace --config configs/memory/paper.pbtxt --fidelity data \
  --json "$out/new.json" --quiet "$@" || exit 2
"$bin/analysis" compare tests/data/ci/baseline.json "$out/new.json" --markdown "$out/compare.md"
