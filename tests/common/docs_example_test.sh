#!/bin/sh
# Docs examples must not drift: runs the block marked `<!-- example: NAME -->` of a docs page as
# written, in a scratch directory that looks like the source root (build/bin, tests, configs), and
# requires every line of the output the page shows after it to be what the commands printed.
# Usage: docs_example_test.sh BIN_DIR SOURCE_DIR PAGE NAME   (PAGE relative to SOURCE_DIR)
set -u
. "$(dirname "$0")/cli_test.sh"  # bin, src, work, fail(), docs_example
page=$src/$3
name=$4
docs_example "$page" "$name" >"$work/example.sh"
docs_example_output "$page" "$name" >"$work/expected"
[ "$(grep -c . "$work/example.sh")" -ge 1 ] || fail "no example block in $page"
[ "$(grep -c . "$work/expected")" -ge 3 ] || fail "no output block after the example in $page"
mkdir -p "$work/root/build" && cd "$work/root" || exit 1
ln -s "$(cd "$bin" && pwd)" build/bin
ln -s "$src/tests" tests
ln -s "$src/configs" configs
sh -e ./../example.sh >"$work/out" 2>&1 || { cat "$work/out"; fail "the example of $page failed"; }
while IFS= read -r line; do
  [ -z "$line" ] && continue
  grep -qxF -- "$line" "$work/out" || { cat "$work/out"; fail "$page shows a line the command no longer prints: $line"; }
done <"$work/expected"
echo "PASS"
