#!/usr/bin/env bash
# The ROS 2 bridges (crates/xrudder-ros2, not a workspace member) against a real DDS peer:
# Cyclone DDS's Python binding (pinned in crates/xrudder-ros2/tests/peer/requirements.txt,
# installed from PyPI into target/venv-ros2; its wheel carries the C library) with the ROS 2
# message types as IDL dataclasses. On loopback with unicast discovery (no multicast on
# `lo` needed), each script bounded in time. The sil's MCAP log is decoded by the Python
# readers of scripts/mcap-check.sh (target/venv-mcap). docs/ros2.md.
set -euo pipefail
cd "$(dirname "$0")/.."
t0=$SECONDS

# The default build is unchanged: the crate is outside the workspace.
if cargo metadata --no-deps --format-version 1 | grep -q '"name":"xrudder-ros2"'; then
  echo "error: xrudder-ros2 became a workspace member" >&2
  exit 1
fi
manifest=crates/xrudder-ros2/Cargo.toml
cargo fmt --manifest-path "$manifest" -- --check
cargo clippy -q --locked --manifest-path "$manifest" --all-targets -- -D warnings
cargo test -q --locked --manifest-path "$manifest" --release
cargo build -q --locked --manifest-path "$manifest" --release
# The gains file of test (b) comes from `xrudder design --export`.
cargo build -q --release -p xrudder-cli

venv=target/venv-ros2
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv" || { apt-get install -y -q python3-venv >/dev/null && python3 -m venv "$venv"; }
fi
"$venv/bin/pip" install -q --disable-pip-version-check -r crates/xrudder-ros2/tests/peer/requirements.txt

# The MCAP readers of scripts/mcap-check.sh: the sil's `--log-format mcap` against its CSV.
venv_mcap=target/venv-mcap
if [ ! -x "$venv_mcap/bin/python" ]; then
  python3 -m venv "$venv_mcap"
fi
"$venv_mcap/bin/pip" install -q --disable-pip-version-check -r crates/xrudder/tests/mcap/requirements.txt
export XRUDDER_MCAP_PY="$PWD/$venv_mcap/bin/python"

export XRUDDER="$PWD/target/release/xrudder"
export XRUDDER_ROS2="$PWD/crates/xrudder-ros2/target/release/xrudder-ros2"
for t in sil_heading autopilot_plant link_loss fuzz; do
  echo "-- $t"
  timeout 300 "$venv/bin/python" "crates/xrudder-ros2/tests/peer/$t.py"
done
echo "ros2 tests: $((SECONDS - t0)) s"
