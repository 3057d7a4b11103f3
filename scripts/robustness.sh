#!/usr/bin/env bash
# Flies every shipped robustness campaign (campaigns/*.toml but the CI smoke campaign and the
# issue-12 fault grid, which `xrudder faultgrid` reads; and campaigns/envelopes/*.toml) with a
# release build on all cores into target/robustness/<campaign>/, then renders
# docs/robustness.md from their summary.json and runs.csv files (scripts/robustness.py).
# Not run by CI: about 3 minutes on a 2-core machine (docs/robustness.md gives the measured time).
#
#   scripts/robustness.sh            fly every campaign afresh (--force), then render
#   scripts/robustness.sh --resume   keep finished campaigns, continue interrupted ones
#   scripts/robustness.sh --render   only render docs/robustness.md from target/robustness/
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
out="${ROBUSTNESS_OUT:-$root/target/robustness}"
resume=false
render_only=false
for a in "$@"; do
  case "$a" in
    --resume) resume=true ;;
    --render) render_only=true ;;
    *) echo "usage: scripts/robustness.sh [--resume | --render]" >&2; exit 2 ;;
  esac
done
threads="$(nproc 2>/dev/null || echo 2)"
files=()
for f in campaigns/*.toml campaigns/envelopes/*.toml; do
  case "$(basename "$f")" in
    smoke.toml | fault-grid.toml) continue ;;
  esac
  files+=("$f")
done
start=$(date +%s)
if ! $render_only; then
  cargo build --release -q -p xrudder-cli
  bin="${CARGO_TARGET_DIR:-$root/target}/release/xrudder"
  mkdir -p "$out"
  for f in "${files[@]}"; do
    name="$(basename "$f" .toml)"
    case "$f" in campaigns/envelopes/*) name="envelope-$name" ;; esac
    t0=$(date +%s)
    # --resume continues a half-flown directory (.campaign-partial/) and leaves a finished one
    # of the same campaign file as it is (xrudder skips it).
    m="--force"
    if $resume; then
      if [ -d "$out/$name/.campaign-partial" ]; then m="--resume"; else m=""; fi
    fi
    "$bin" campaign "$f" --out "$out/$name" --threads "$threads" $m --quiet > /dev/null
    echo "$name: $(( $(date +%s) - t0 )) s" >&2
  done
fi
wall=$(( $(date +%s) - start ))
python3 scripts/robustness.py --out "$out" --doc docs/robustness.md --threads "$threads" \
  $($render_only || echo "--wall-s $wall") "${files[@]}"
$render_only && echo "wrote docs/robustness.md" >&2 || echo "wrote docs/robustness.md (flown and rendered in $wall s)" >&2
