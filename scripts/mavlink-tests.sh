#!/usr/bin/env bash
# The MAVLink bridges against a real client: pymavlink (pinned in
# crates/xrudder-mavlink/tests/peer/requirements.txt, installed from PyPI into
# target/venv-mavlink) flies `xrudder sil`, drives `xrudder autopilot` and fuzzes both, on
# loopback only, each script bounded in time. Also checks that the default build of the
# binary does not pull the mavlink crate. docs/deploy.md § MAVLink.
set -euo pipefail
cd "$(dirname "$0")/.."

if cargo tree -p xrudder-cli -e normal --prefix none | grep -Eq '^mavlink(-core)? '; then
  echo "error: the default xrudder-cli build pulls the mavlink crate" >&2
  exit 1
fi
cargo clippy -q -p xrudder-cli --features mavlink --all-targets -- -D warnings
cargo build -q --release -p xrudder-cli --features mavlink

venv=target/venv-mavlink
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv" || { apt-get install -y -q python3-venv >/dev/null && python3 -m venv "$venv"; }
fi
"$venv/bin/pip" install -q --disable-pip-version-check -r crates/xrudder-mavlink/tests/peer/requirements.txt

export XRUDDER="$PWD/target/release/xrudder"
for t in sil_heading autopilot_plant fuzz; do
  echo "-- $t"
  timeout 300 "$venv/bin/python" "crates/xrudder-mavlink/tests/peer/$t.py"
done
echo "-- latency (message in -> command out, loopback)"
cargo bench -q -p xrudder-mavlink --bench latency -- 5000
