#!/usr/bin/env bash
# One shard of a stickslip study per array task. Submitted by submit.sh, which sets
# the array size and STUDY, SHARDS and OUT; see the README ("Clusters").
#SBATCH --job-name=stickslip-shard
#SBATCH --array=0-3
# (submit.sh overrides the array with --array=0-(SHARDS-1): it must match SHARDS)
#SBATCH --cpus-per-task=8
#SBATCH --time=04:00:00
#SBATCH --output=stickslip-shard-%A_%a.out
set -euo pipefail
: "${STUDY:?set STUDY to the study file}" "${SHARDS:?set SHARDS to the number of shards}" "${OUT:?set OUT to the output directory}"
BIN="${STICKSLIP:-stickslip}"
# --resume makes a requeued or restarted task continue from its journal.
if [ -d "$OUT/shard-${SLURM_ARRAY_TASK_ID}-of-${SHARDS}/.journal" ]; then resume=--resume; else resume=; fi
"$BIN" run "$STUDY" --shard "${SLURM_ARRAY_TASK_ID}/${SHARDS}" --out "$OUT" \
  --threads "${SLURM_CPUS_PER_TASK:-1}" --quiet $resume
