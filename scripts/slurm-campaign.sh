#!/usr/bin/env bash
# Submits a campaign to Slurm as a job array, one shard per array task, and a merge job that
# runs when every shard has succeeded (docs/cluster.md).
#
#   scripts/slurm-campaign.sh CAMPAIGN.toml OUTDIR [SHARDS] [-- SBATCH-OPTIONS...]
#
# e.g. scripts/slurm-campaign.sh campaigns/fin-failures.toml /scratch/ff 16 -- --partition=short
#
# Task K (SLURM_ARRAY_TASK_ID = K - 1) runs
#   xrudder campaign CAMPAIGN --shard K/SHARDS --out OUTDIR/shard-K --threads $SLURM_CPUS_PER_TASK
# (with --resume when OUTDIR/shard-K holds an interrupted run of it)
# and the merge job runs `xrudder campaign merge OUTDIR/shard-* --out OUTDIR/merged`.
# XRUDDER (default: target/release/xrudder) must be reachable from the compute nodes, as
# must the campaign file and the scenario and vehicle files it names; CPUS (default 4) is
# the cores per shard. After a failed or killed task, submit the same command line again:
# finished shards are skipped at once, an interrupted one resumes, and a new merge follows.
set -euo pipefail
if [ $# -lt 2 ]; then
  sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
fi
campaign="$(realpath "$1")"
out="$(realpath -m "$2")"
shards="${3:-8}"
shift $(( $# >= 3 ? 3 : 2 ))
if [ "${1:-}" = "--" ]; then shift; fi
case "$shards" in
  '' | *[!0-9]*) echo "slurm-campaign.sh: SHARDS must be a positive integer, got '$shards'" >&2; exit 2 ;;
esac
[ "$shards" -ge 1 ] || { echo "slurm-campaign.sh: SHARDS must be at least 1" >&2; exit 2; }
[ -f "$campaign" ] || { echo "slurm-campaign.sh: no campaign file $campaign" >&2; exit 2; }
bin="$(realpath "${XRUDDER:-target/release/xrudder}")"
[ -x "$bin" ] || { echo "slurm-campaign.sh: no xrudder binary at $bin (cargo build --release, or set XRUDDER)" >&2; exit 2; }
cpus="${CPUS:-4}"
# Refuse a bad file here, before anything is queued.
"$bin" campaign "$campaign" --shard "1/$shards" --dry-run > /dev/null
mkdir -p "$out/logs"

# One shard per task. A shard directory that holds an interrupted run (.campaign-partial/) is
# resumed, an empty one is started, a finished one is left alone (xrudder skips a finished
# slice of the same campaign file).
array=$(sbatch --parsable "$@" \
  --job-name="xrudder-$(basename "$campaign" .toml)" \
  --array="0-$(( shards - 1 ))" \
  --cpus-per-task="$cpus" \
  --output="$out/logs/shard-%a.out" \
  --wrap="k=\$((SLURM_ARRAY_TASK_ID + 1)); d='$out'/shard-\$k; \
if [ -d \"\$d/.campaign-partial\" ]; then r=--resume; else r=; fi; \
exec '$bin' campaign '$campaign' --shard \$k/$shards --out \"\$d\" --threads \${SLURM_CPUS_PER_TASK:-1} --quiet \$r")
echo "shards: job array $array (${shards} tasks)"

# The merge, once every task of the array has exited 0.
merge=$(sbatch --parsable "$@" \
  --job-name="xrudder-merge-$(basename "$campaign" .toml)" \
  --dependency="afterok:${array}" \
  --cpus-per-task=1 \
  --output="$out/logs/merge.out" \
  --wrap="exec '$bin' campaign merge '$out'/shard-* --out '$out/merged'")
echo "merge: job $merge (after $array succeeds) -> $out/merged"
