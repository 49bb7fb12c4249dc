#!/bin/sh
# Docs examples must not drift: runs README.md's "example: vocabulary" block as written, from a scratch
# directory with the built tools on PATH; every command must succeed.
# Usage: vocabulary_docs_test.sh BIN_DIR SOURCE_DIR
set -u
. "$(dirname "$0")/../common/cli_test.sh"  # bin, src, work, fail(), docs_example
bin=$(cd "$bin" && pwd)
docs_example "$src/README.md" vocabulary >"$work/example.sh"
[ "$(grep -c . "$work/example.sh")" -ge 3 ] || fail "no example block found in README.md"
cd "$work" || exit 1
PATH="$bin:$PATH" sh -e -x ./example.sh >"$work/out" 2>&1 || { cat "$work/out"; fail "the README example failed"; }
grep -q 'banks: 4' "$work/out" || { cat "$work/out"; fail "describe-config did not show the overrides file's banks"; }
[ -s v.json ] && [ -s bb.json ] || fail "the example wrote no JSON"
echo "PASS"
