#!/usr/bin/env bash
# GNU parallel over ssh: one shard per host slot, each host with this repository at the same
# path and built (`cargo build --release`). Adapt HOSTS, REPO and the grid, then run it from a
# machine that reaches the hosts; it fetches every shard back and merges them here.
# Re-running it resumes every unfinished shard (same command, same --out).
set -euo pipefail
HOSTS=${HOSTS:-"2/node1,2/node2,2/node3,2/node4"}   # parallel's N/host: N shards at once
REPO=${REPO:-cadence}                               # the repository, relative to $HOME there
SHARDS=${SHARDS:-8}
OUT=${OUT:-sweeps/boundary-layer}
mkdir -p "$OUT"
seq 1 "$SHARDS" | parallel --sshlogin "$HOSTS" --workdir "$REPO" --return "$OUT/shard-{}" \
  --cleanup=false --halt now,fail=1 \
  "scripts/sweep --config config/default.toml \
     --param 'fast.ism.boundary_layer=[0,0,0];[0.02,0.035,0.085]' \
     --seeds 20 --jobs 1 --shard {}/$SHARDS --out $OUT/shard-{}"
dirs=()
for i in $(seq 1 "$SHARDS"); do dirs+=("$OUT/shard-$i"); done
exec "$(dirname "$0")/../sweep" merge "${dirs[@]}" --out "$OUT/all"
