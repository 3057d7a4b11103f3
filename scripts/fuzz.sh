#!/usr/bin/env bash
# The long mode of the seeded mutation fuzzer (crates/xrudder-cli/tests/fuzz.rs) on the
# release binary: scripts/fuzz.sh [CASES [SEED]], 50,000 cases from seed 1 by default.
#
# Each case is bounded (durations capped at 60 s, at most 4 Monte Carlo runs) and killed
# after XRUDDER_FUZZ_WALL_S seconds (default 10; counted as a hang). XRUDDER_FUZZ_JOBS cases
# run at once (default: the number of cores). Prints the summary (cases, exit statuses,
# panics, hangs, non-finite values with exit 0, exit-2 messages naming the changed key) and
# writes it to target/fuzz/summary-seedSEED.txt; each failing case is saved as
# target/fuzz/seedSEED-caseN/ (the files it read and args.txt, the command line to rerun).
# XRUDDER_FUZZ_BUDGET_S stops starting cases after that many seconds (for a timed campaign).
# Exit status: 0 when every case passed, 1 otherwise.
set -uo pipefail
cd "$(dirname "$0")/.."
cases=${1:-50000}
seed=${2:-1}
cargo build --release -p xrudder-cli || exit 1
export XRUDDER_FUZZ_CASES="$cases" XRUDDER_FUZZ_SEED="$seed"
export XRUDDER_FUZZ_BIN="$PWD/target/release/xrudder"
export XRUDDER_FUZZ_WALL_S="${XRUDDER_FUZZ_WALL_S:-10}"
export XRUDDER_FUZZ_JOBS="${XRUDDER_FUZZ_JOBS:-$(nproc 2>/dev/null || echo 2)}"
cargo test -p xrudder-cli --test fuzz fuzz_campaign -- --nocapture --test-threads 1 \
    >target/fuzz-test.log 2>&1
status=$?
grep -a '^fuzz: .* cases done' target/fuzz-test.log | tail -1
cat "target/fuzz/summary-seed$seed.txt" 2>/dev/null || tail -40 target/fuzz-test.log
exit $((status == 0 ? 0 : 1))
