#!/usr/bin/env bash
# A Slurm array job: one task per shard of one sweep. Adapt the paths, the grid and the
# partition, then:   sbatch --array=1-8 scripts/cluster/sweep.sbatch
# and, once every task has ended (or as a dependent job):
#   scripts/sweep merge sweeps/boundary-layer/shard-{1..8} --out sweeps/boundary-layer/all
#SBATCH --job-name=cadence-sweep
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=02:00:00
#SBATCH --output=sweeps/boundary-layer/slurm-%A_%a.out
set -euo pipefail
cd "${SLURM_SUBMIT_DIR:?run under sbatch}"
shards=${SLURM_ARRAY_TASK_COUNT:?submit with --array=1-N}
i=${SLURM_ARRAY_TASK_ID:?submit with --array=1-N}
# A task that is requeued (a lost node) resumes its shard: same command, same --out.
exec scripts/sweep --config config/default.toml \
  --param 'fast.ism.boundary_layer=[0,0,0];[0.02,0.035,0.085]' \
  --seeds 20 --jobs "${SLURM_CPUS_PER_TASK:-2}" \
  --shard "$i/$shards" --out "sweeps/boundary-layer/shard-$i"
