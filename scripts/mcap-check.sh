#!/usr/bin/env bash
# MCAP run logs against the Python readers: `mcap` + `mcap-ros2-support` and `rosbags`
# (pinned in crates/xrudder/tests/mcap/requirements.txt, installed from PyPI into
# target/venv-mcap) decode `simulate --log-format mcap` on paper-heading and lake-heading, and
# every value must equal the CSV of the same run (crates/xrudder/tests/mcap/check_mcap.py);
# two runs must give the same bytes; `compare --log-format mcap` writes one .mcap per run;
# `xrudder sil --log-format mcap` flown by `xrudder autopilot` (MAVLink on loopback, both
# built with the feature `mavlink` too) gives the same bytes twice and the CSV's values.
# Also: clippy and the Rust test with the feature, and the default build does not pull the
# mcap crate. docs/logs.md.
set -euo pipefail
cd "$(dirname "$0")/.."
t0=$(date +%s)

if cargo tree -p xrudder-cli -e normal --prefix none | grep -Eq '^mcap '; then
  echo "error: the default xrudder-cli build pulls the mcap crate" >&2
  exit 1
fi
cargo clippy -q -p xrudder -p xrudder-cli --features xrudder/mcap,xrudder-cli/mcap,xrudder-cli/mavlink --all-targets -- -D warnings
cargo test -q -p xrudder --features mcap --test mcap_log --test identify_mcap
cargo test -q -p xrudder-cli --features mcap --test log_format
cargo build -q --release -p xrudder-cli --features mcap,mavlink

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

# The MAVLink sil: xrudder autopilot flies it in lockstep (the sil binds first; the autopilot
# is bounded by `timeout` and stopped when the sil is done).
"$bin" design --scenario scenarios/paper-heading.toml --export "$out/paper.xrg" >/dev/null
port=$((20000 + $$ % 20000))
for run in csv mcap again; do
  fmt=$([ "$run" = csv ] && echo csv || echo mcap)
  "$bin" sil scenarios/paper-heading.toml --mavlink "udpin:127.0.0.1:$port" --out "$out/sil-$run" \
    --log-format "$fmt" --timeout-s 20 >/dev/null &
  sil=$!
  sleep 0.3
  timeout 120 "$bin" autopilot "$out/paper.xrg" --controller lqr \
    --mavlink "udpout:127.0.0.1:$port" --duration-s 110 >/dev/null &
  ap=$!
  rc=0
  wait "$sil" || rc=$?
  kill "$ap" 2>/dev/null || true
  wait "$ap" 2>/dev/null || true
  [ "$rc" = 0 ] || { echo "error: xrudder sil ($run) exited $rc" >&2; exit 1; }
done
cmp "$out/sil-mcap/sil.mcap" "$out/sil-again/sil.mcap"
cmp "$out/sil-mcap/sil-metrics.json" "$out/sil-csv/sil-metrics.json"
grep -q '"sil.mcap"' "$out/sil-mcap/outputs.json"
"$venv/bin/python" crates/xrudder/tests/mcap/check_mcap.py "$out/sil-mcap/sil.mcap" "$out/sil-csv/sil.csv"
echo "mcap-check: $(( $(date +%s) - t0 )) s"
