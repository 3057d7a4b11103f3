#!/usr/bin/env bash
# MCAP run logs against the Python readers: `mcap` + `mcap-ros2-support` and `rosbags`
# (pinned in crates/xrudder/tests/mcap/requirements.txt, installed from PyPI into
# target/venv-mcap) decode `simulate --log-format mcap` on paper-heading and lake-heading, and
# every value must equal the CSV of the same run (crates/xrudder/tests/mcap/check_mcap.py);
# two runs must give the same bytes; `compare --log-format mcap` writes one .mcap per run.
# Also: clippy and the Rust test with the feature, and the default build does not pull the
# mcap crate. docs/logs.md.
set -euo pipefail
cd "$(dirname "$0")/.."
t0=$(date +%s)

if cargo tree -p xrudder-cli -e normal --prefix none | grep -Eq '^mcap '; then
  echo "error: the default xrudder-cli build pulls the mcap crate" >&2
  exit 1
fi
cargo clippy -q -p xrudder -p xrudder-cli --features xrudder/mcap,xrudder-cli/mcap --all-targets -- -D warnings
cargo test -q -p xrudder --features mcap --test mcap_log
cargo test -q -p xrudder-cli --features mcap --test log_format
cargo build -q --release -p xrudder-cli --features mcap

venv=target/venv-mcap
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv" || { apt-get install -y -q python3-venv >/dev/null && python3 -m venv "$venv"; }
fi
"$venv/bin/pip" install -q --disable-pip-version-check -r crates/xrudder/tests/mcap/requirements.txt

bin=target/release/xrudder
out=target/ci-mcap
rm -rf "$out"
for s in paper-heading lake-heading; do
  for c in lqr l1ac; do
    "$bin" simulate "scenarios/$s.toml" --controller "$c" --out "$out/$s/csv" --quiet >/dev/null
    "$bin" simulate "scenarios/$s.toml" --controller "$c" --out "$out/$s/mcap" --log-format mcap --quiet >/dev/null
    "$bin" simulate "scenarios/$s.toml" --controller "$c" --out "$out/$s/again" --log-format mcap --quiet >/dev/null
    cmp "$out/$s/mcap/$c.mcap" "$out/$s/again/$c.mcap"
    grep -q "\"$c.mcap\"" "$out/$s/mcap/outputs.json"
    "$venv/bin/python" crates/xrudder/tests/mcap/check_mcap.py "$out/$s/mcap/$c.mcap" "$out/$s/csv/$c.csv"
  done
done
"$bin" compare scenarios/paper-heading.toml --out "$out/compare" --log-format mcap --quiet >/dev/null
"$bin" compare scenarios/paper-heading.toml --out "$out/compare-csv" --quiet >/dev/null
for c in lqr l1ac mrac; do
  "$venv/bin/python" crates/xrudder/tests/mcap/check_mcap.py "$out/compare/$c.mcap" "$out/compare-csv/$c.csv"
done
cmp "$out/compare/metrics.json" "$out/compare-csv/metrics.json"
echo "mcap-check: $(( $(date +%s) - t0 )) s"
