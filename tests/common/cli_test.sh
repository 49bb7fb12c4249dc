# Sourced by the shell tests of the CLIs (`. "$(dirname "$0")/../common/cli_test.sh"`), which ctest runs
# as `sh TEST.sh BIN_DIR SOURCE_DIR`: names the two arguments, makes a scratch directory that is removed
# when the test exits, and fail(), which prints the reason and exits 1.
bin=$1
src=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

# docs_example FILE NAME: the commands of the block marked `<!-- example: NAME ... -->` in FILE (the
# first ```sh block after the marker); docs_example_output FILE NAME: the ``` block after that one,
# the output the docs show for those commands.
docs_example() {
  awk -v name="$2" 'index($0, "<!-- example: " name) == 1 { found = 1; next }
       found && /^```sh/ { inside = 1; next }
       inside && /^```/ { exit }
       inside { print }' "$1"
}
docs_example_output() {
  awk -v name="$2" 'index($0, "<!-- example: " name) == 1 { found = 1; next }
       found && /^```/ { blocks++; if (blocks == 3) { inside = 1; next } }
       inside && /^```/ { exit }
       inside { print }' "$1"
}
