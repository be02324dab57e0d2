#!/usr/bin/env bash
# Usage: scripts/slurm/submit.sh STUDY SHARDS [OUT] [-- SBATCH_OPTIONS...]
# Submits a job array of SHARDS tasks (#SBATCH --array=0-(SHARDS-1)), one shard each,
# then a merge job that runs only when every task has succeeded (afterok). Options
# after `--` go to both sbatch calls, for example `-- --cpus-per-task=4 --partition=short`
# where the scripts' own #SBATCH lines do not fit the cluster.
set -euo pipefail
usage="usage: submit.sh STUDY SHARDS [OUT] [-- SBATCH_OPTIONS...]"
study=${1:?$usage}
shards=${2:?$usage}
shift 2
out=results/$(basename "$study" .json)
if [ $# -gt 0 ] && [ "$1" != "--" ]; then
  out=$1
  shift
fi
options=()
if [ $# -gt 0 ]; then
  [ "$1" = "--" ] || { echo "$usage" >&2; exit 2; }
  shift
  options=("$@")
fi
here=$(dirname "$0")
export STUDY="$study" SHARDS="$shards" OUT="$out"
array=$(sbatch --parsable --array=0-$((shards - 1)) --export=ALL "${options[@]}" "$here/shard.sbatch")
merge=$(sbatch --parsable --dependency=afterok:"$array" --export=ALL "${options[@]}" "$here/merge.sbatch")
echo "submitted shards as job $array and the merge as job $merge; results in $out"
