#!/bin/bash
# README command 1: set up (packages, configure, build), then run the main job on the embedded default
# scene: record a trace, replay it through the paper's memory system in data mode, and write the report
# and images into out/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
build=${VOLMEM_BUILD_DIR:-build}
out=${VOLMEM_OUT:-out}
mkdir -p "$out"
"$build/bin/tracegen" record --default-scene --out "$out/default.trace"
"$build/bin/tracegen" info "$out/default.trace"
"$build/bin/replay" run "$out/default.trace" --config configs/memory/paper.pbtxt --fidelity data \
  --image-dir "$out/images" --json "$out/report.json"
echo "demo: trace $out/default.trace, report $out/report.json, images in $out/images/"
