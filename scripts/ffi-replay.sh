#!/usr/bin/env bash
# The C example against the C ABI: export the paper vehicle's gains for paper-heading, fly
# each of the five controllers with `simulate --io-log`, build examples/c/replay.c with the
# system cc against the static library and replay every run's autopilot calls through the C
# ABI; it fails unless every fin command equals the simulator's bit for bit.
#   scripts/ffi-replay.sh [SCENARIO]   (default scenarios/paper-heading.toml; output under
#                                       target/ffi-replay)
set -euo pipefail
cd "$(dirname "$0")/.."
scenario=${1:-scenarios/paper-heading.toml}
target=${CARGO_TARGET_DIR:-target}
out=$target/ffi-replay
rm -rf "$out"
mkdir -p "$out"

cargo build --release -q -p xrudder-ffi -p xrudder-cli
xr=$target/release/xrudder
"$xr" design --scenario "$scenario" --export "$out/gains.bin" >/dev/null
make -s -C examples/c ROOT="$PWD" OUT="$PWD/$out" XR_LIB="$PWD/$target/release/libxrudder_ffi.a"

status=0
for k in lqr l1ac mrac pid smc; do
  "$xr" simulate "$scenario" --controller "$k" --io-log --out "$out/$k" --quiet >/dev/null
  "$out/replay" "$out/gains.bin" "$out/$k/$k.io.csv" "$k" || status=1
done
exit $status
