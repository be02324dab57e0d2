#!/usr/bin/env bash
# Merges the shards of a stickslip study once every array task has succeeded.
#SBATCH --job-name=stickslip-merge
#SBATCH --cpus-per-task=1
#SBATCH --time=00:30:00
#SBATCH --output=stickslip-merge-%j.out
set -euo pipefail
: "${SHARDS:?set SHARDS}" "${OUT:?set OUT}"
BIN="${STICKSLIP:-stickslip}"
dirs=()
for ((k = 0; k < SHARDS; k++)); do dirs+=("$OUT/shard-$k-of-$SHARDS"); done
"$BIN" merge "${dirs[@]}" --out "$OUT"
