#!/usr/bin/env bash
# Usage: scripts/slurm/submit.sh STUDY SHARDS [OUT]
# Submits a job array of SHARDS tasks (#SBATCH --array=0-(SHARDS-1)), one shard each,
# then a merge job that runs only when every task has succeeded (afterok).
set -euo pipefail
study=${1:?usage: submit.sh STUDY SHARDS [OUT]}
shards=${2:?usage: submit.sh STUDY SHARDS [OUT]}
out=${3:-results/$(basename "$study" .json)}
here=$(dirname "$0")
export STUDY="$study" SHARDS="$shards" OUT="$out"
array=$(sbatch --parsable --array=0-$((shards - 1)) --export=ALL "$here/shard.sbatch")
merge=$(sbatch --parsable --dependency=afterok:"$array" --export=ALL "$here/merge.sbatch")
echo "submitted shards as job $array and the merge as job $merge; results in $out"
