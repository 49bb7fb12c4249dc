#!/bin/sh
# One point of an `analysis sweep` per Slurm array task (docs/analysis/cluster.md).
#
#   analysis sweep ... --out "$SWEEP" --emit-jobs > "$SWEEP/jobs.txt"     # once, on the login node
#   sbatch --array=0-$(($(wc -l < "$SWEEP/jobs.txt") - 1)) docs/analysis/sweep-array.sh "$SWEEP/jobs.txt"
#   analysis collect "$SWEEP"                                             # after the array finished
#
# Task i runs line i + 1 of the jobs file: one `replay run` command that reads the trace and config
# named by absolute path (shared storage, e.g. NFS or Lustre, seen by every node) and writes its
# point report into the sweep directory (temporary name + rename, so a killed task leaves nothing
# that `collect` would merge). Array indices start at 0 (Slurm's default for --array=0-N).
# Exit status: the replay's (0 ok, 2 bad input, 3 internal, 4 I/O); 2 if the task has no line.
#SBATCH --job-name=volmem-sweep
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --time=01:00:00
#SBATCH --output=volmem-sweep-%A_%a.out
set -u
jobs_file=${1:?usage: sbatch --array=0-N sweep-array.sh JOBS_FILE (the output of analysis sweep --emit-jobs)}
task=${SLURM_ARRAY_TASK_ID:?not a Slurm array task: SLURM_ARRAY_TASK_ID is not set (submit with sbatch --array)}
case $task in
  '' | *[!0-9]*) echo "error: SLURM_ARRAY_TASK_ID: '$task' is not an array index" >&2; exit 2 ;;
esac
[ -r "$jobs_file" ] || { echo "error: $jobs_file: cannot read the jobs file" >&2; exit 4; }
line=$(sed -n "$((task + 1))p" "$jobs_file")
[ -n "$line" ] || { echo "error: $jobs_file: no line $((task + 1)) for array task $task (the file has $(wc -l < "$jobs_file"))" >&2; exit 2; }
# the line is a shell command, quoted by analysis sweep --emit-jobs
exec sh -c "$line"
