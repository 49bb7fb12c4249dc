#!/bin/sh
# One vocabulary across the tools (README "Vocabulary"), through the real CLIs: the canonical names work
# and the old spellings still do with the same result (--n/--subcube-edge, --jobs/--threads,
# --report/--json); frame images are frame_00000.png for tracegen and replay; the replay table speaks the
# JSON's names with units, frames as A:B and sizes in KiB/MiB; --config takes a built-in preset name;
# --set-file applies like the equivalent --set flags and refuses bad files naming file:line.
# Usage: vocabulary_cli_test.sh BIN_DIR SOURCE_DIR
set -u
bin=$(cd "$1" && pwd)
src=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
trace=$src/tests/data/ci/scene.trace
cfg=$src/configs/memory/paper.pbtxt
py=/usr/bin/python3
# the same JSON document apart from the replay's own speed (wall time differs run to run)
same_json() {  # a.json b.json: exit 0 if they match
  $py - "$1" "$2" <<'EOF'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
for d in (a, b):
    d.pop("replay_speed", None)
sys.exit(0 if a == b else 1)
EOF
}
expect_bad_input() {  # name, pattern the error must contain, command...
  name=$1 pattern=$2
  shift 2
  "$@" >"$work/out" 2>"$work/err"
  rc=$?
  [ $rc = 2 ] || fail "$name: exit $rc, expected 2 ($(cat "$work/err"))"
  grep -q -- "$pattern" "$work/err" || fail "$name: error lacks '$pattern': $(cat "$work/err")"
}

# ---- replay: --json (canonical) and --report (alias) write the same report; the table's vocabulary
"$bin/replay" run "$trace" --config "$cfg" --json "$work/new.json" >"$work/table.txt" || fail "replay --json"
"$bin/replay" run "$trace" --config "$cfg" --report "$work/old.json" --quiet || fail "replay --report"
same_json "$work/new.json" "$work/old.json" || fail "--json and --report reports differ"
for word in samples cycles ideal_cycles fps stall.demand_miss stall.bank_wait stall.write_block stall.bandwidth \
    stall.port_contention hazards subcube_fills main_cache_reads post_cache_hits '(cycles)' '(frames/s)' \
    'frames 0:3' 'MiB' 'KiB'; do
  grep -qF -- "$word" "$work/table.txt" || fail "replay table lacks '$word': $(cat "$work/table.txt")"
done
for old in pc_hits write_blk ' ports' Kbit ' MB;' 'frames 0\.\.3'; do
  grep -q -- "$old" "$work/table.txt" && fail "replay table still says '$old'"
done
# the table's total row equals the JSON's totals (the names mean the same numbers)
$py - "$work/table.txt" "$work/new.json" <<'EOF' || fail "table totals differ from the JSON"
import json, sys
lines = open(sys.argv[1]).read().splitlines()
names = lines[1].split()
total = next(l for l in lines if l.startswith("total")).split()
t = json.load(open(sys.argv[2]))["totals"]
for name, cell in zip(names[1:], total[1:]):
    want = t.get("stall_cycles", {}).get(name[6:], 0) if name.startswith("stall.") else t.get(name, 0)
    if name == "fps":
        assert abs(float(cell) - float(want)) < 1e-3 * max(1.0, float(want)), (name, cell, want)
    else:
        assert int(cell) == int(want), (name, cell, want)
EOF

# ---- --config: a built-in preset name, from a directory without configs/
mkdir "$work/elsewhere"
(cd "$work/elsewhere" && "$bin/replay" run "$trace" --config paper --json "$work/byname.json" --quiet) ||
  fail "replay --config paper"
same_json "$work/new.json" "$work/byname.json" || fail "--config paper and --config configs/memory/paper.pbtxt differ"
(cd "$work/elsewhere" && "$bin/replay" describe-config hbm2 >"$work/hbm2.txt") || fail "describe-config hbm2"
"$bin/replay" describe-config "$src/configs/memory/hbm2.pbtxt" | cmp -s - "$work/hbm2.txt" ||
  fail "describe-config hbm2 differs from the file"
expect_bad_input "unknown preset" "presets: .*paper" "$bin/replay" run "$trace" --config nosuch --quiet
expect_bad_input "missing file" "nosuch.pbtxt" "$bin/replay" run "$trace" --config "$work/nosuch.pbtxt" --quiet

# ---- --set-file: same config as the equivalent --set flags; --set wins; in run, fidelity and sweep
printf '# faster memory\ncache { banks: 4 }\nrdram { request_latency_ns: 60.5 sustained_bandwidth_mbs: 400 }\nprefetch { mode: NONE }\n' \
  >"$work/o.pbtxt"
"$bin/replay" describe-config paper --set-file "$work/o.pbtxt" >"$work/file.txt" || fail "describe-config --set-file"
"$bin/replay" describe-config paper --set cache.banks=4 --set rdram.request_latency_ns=60.5 \
  --set rdram.sustained_bandwidth_mbs=400 --set prefetch.mode=NONE >"$work/sets.txt" || fail "describe-config --set"
cmp -s "$work/file.txt" "$work/sets.txt" || fail "--set-file and the equivalent --set differ: $(diff "$work/file.txt" "$work/sets.txt")"
cmp -s "$work/file.txt" "$work/hbm2.txt" && fail "the overrides changed nothing"
"$bin/replay" describe-config paper --set-file "$work/o.pbtxt" --set cache.banks=3 | grep -q 'banks: 3' ||
  fail "--set does not win over --set-file"
"$bin/replay" run "$trace" --config paper --set-file "$work/o.pbtxt" --json "$work/file.json" --quiet || fail "run --set-file"
"$bin/replay" run "$trace" --config paper --set cache.banks=4 --set rdram.request_latency_ns=60.5 \
  --set rdram.sustained_bandwidth_mbs=400 --set prefetch.mode=NONE --json "$work/sets.json" --quiet || fail "run --set"
same_json "$work/file.json" "$work/sets.json" || fail "run --set-file and the equivalent --set differ"
same_json "$work/file.json" "$work/new.json" && fail "run --set-file changed nothing"
"$bin/analysis" fidelity "$trace" --config paper --set-file "$work/o.pbtxt" --levels timing,analytic --json "$work/fid.json" \
  --quiet || fail "analysis fidelity --set-file"
# bad overrides files: exit 2, the file and its line named
printf 'cache {\n  bankz: 4\n}\n' >"$work/unknown.pbtxt"
expect_bad_input "unknown field" "unknown.pbtxt: line 2 col 3" "$bin/replay" run "$trace" --config paper --set-file "$work/unknown.pbtxt" --quiet
grep -q "bankz" "$work/err" || fail "unknown field: the field is not named: $(cat "$work/err")"
printf 'pipelines: 2\nrdram { request_latency_ns: fast }\n' >"$work/value.pbtxt"
expect_bad_input "bad value" "value.pbtxt: line 2" "$bin/replay" describe-config paper --set-file "$work/value.pbtxt"
printf 'cache { banks: 4\n' >"$work/unclosed.pbtxt"
expect_bad_input "unclosed brace" "unclosed.pbtxt: line" "$bin/analysis" fidelity "$trace" --config paper --set-file "$work/unclosed.pbtxt" --quiet
printf '# nothing\n' >"$work/empty.pbtxt"
expect_bad_input "empty overrides file" "empty.pbtxt: sets no field" "$bin/replay" describe-config paper --set-file "$work/empty.pbtxt"
expect_bad_input "missing overrides file" "absent.pbtxt" "$bin/replay" describe-config paper --set-file "$work/absent.pbtxt"
printf 'cache { banks: 1 }\n' >"$work/invalid.pbtxt"
expect_bad_input "invalid value" "cache.banks" "$bin/replay" describe-config paper --set-file "$work/invalid.pbtxt"

# ---- analysis: --subcube-edge and --n, --threads and --jobs give the same results
"$bin/analysis" bank-bound --volume-edge 16 --subcube-edge 4 --threads 1 --json "$work/bb-new.json" >/dev/null ||
  fail "bank-bound --subcube-edge --threads"
"$bin/analysis" bank-bound --volume-edge 16 --n 4 --threads 1 --json "$work/bb-old.json" >/dev/null || fail "bank-bound --n"
cmp -s "$work/bb-new.json" "$work/bb-old.json" || fail "bank-bound --subcube-edge vs --n differ"
"$bin/analysis" bank-bound --volume-edge 16 --subcube-edge 8 --threads 1 --json "$work/bb-8.json" >/dev/null || fail "bank-bound n=8"
cmp -s "$work/bb-new.json" "$work/bb-8.json" && fail "bank-bound ignores --subcube-edge"
"$bin/analysis" sram --volume-edge 32 --subcube-edge 4,8 --analytic-only >"$work/sram-new.txt" || fail "sram --subcube-edge"
"$bin/analysis" sram --volume-edge 32 --n 4,8 --analytic-only >"$work/sram-old.txt" || fail "sram --n"
cmp -s "$work/sram-new.txt" "$work/sram-old.txt" || fail "sram --subcube-edge vs --n differ"
grep -q KiB "$work/sram-new.txt" || fail "sram does not print KiB"
for flag in --threads --jobs; do
  "$bin/analysis" sweep --trace "$trace" --config paper --set-file "$work/o.pbtxt" --vary cache.banks=3,5 \
    --fidelity analytic $flag 1 --out "$work/sweep$flag" --quiet >/dev/null || fail "sweep $flag"
done
cmp -s "$work/sweep--threads/summary.csv" "$work/sweep--jobs/summary.csv" || fail "sweep --threads vs --jobs differ"
$py - "$work/sweep--threads/points" <<'EOF' || fail "the sweep's points lack the --set-file overrides"
import json, pathlib, sys
points = sorted(pathlib.Path(sys.argv[1]).glob("*.json"))
assert len(points) == 2, points
for p in points:
    c = json.load(open(p))["config"]
    assert c["rdram"]["request_latency_ns"] == 60.5 and c["prefetch"]["mode"] == "NONE", (p, c["rdram"], c["prefetch"])
EOF

# ---- frame images: one name pattern, frame_00000.png, for tracegen --png-dir and replay --image-dir
"$bin/tracegen" render --volume spheres:size=16 --path orbit:frames=2 --image 16x16 --png-dir "$work/png" --quiet ||
  fail "tracegen render"
[ -f "$work/png/frame_00000.png" ] && [ -f "$work/png/frame_00001.png" ] || fail "tracegen wrote $(ls "$work/png")"
"$bin/replay" run "$trace" --config paper --fidelity data --frames 0:1 --image-dir "$work/img" --quiet || fail "replay --image-dir"
[ -f "$work/img/frame_00000.png" ] && [ -f "$work/img/frame_00000.exact" ] || fail "replay wrote $(ls "$work/img")"
echo "PASS"
