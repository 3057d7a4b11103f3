#!/usr/bin/env bash
# Regenerate every figure, the HTML reports and docs/paper-reproduction.md from the shipped
# scenarios (both presets). Outputs go to out/reproduce/ (not committed).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo run --release -p xrudder-cli -- reproduce --scenarios scenarios --out out/reproduce --doc docs/paper-reproduction.md
