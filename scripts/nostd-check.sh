#!/usr/bin/env bash
# The core, with its gains loader and flight controller, in a host `#![no_std]` staticlib
# (own panic handler, panic = "abort", no global allocator: a dependency that pulls in std or
# alloc fails the link), with a `design --emit rust` source compiled in and checked against
# the binary export of the same design by a C program built with the system cc.
set -euo pipefail
cd "$(dirname "$0")/.."
out=$PWD/target/nostd-check
mkdir -p "$out"
cargo run -q --release -p xrudder-cli -- design --scenario scenarios/paper-heading.toml --export "$out/gains.xrg" >/dev/null
cargo run -q --release -p xrudder-cli -- design --scenario scenarios/paper-heading.toml --export "$out/gains.rs" --emit rust >/dev/null
XRUDDER_GAINS_RS="$out/gains.rs" XRUDDER_GAINS_BIN="$out/gains.xrg" \
  cargo build -q --release --manifest-path crates/xrudder-nostd-check/Cargo.toml \
  --target-dir "$out/target"
lib="$out/target/release/libxrudder_nostd_check.a"
# No std or alloc symbol may be in the archive.
if nm "$lib" 2>/dev/null | grep -E ' [TU] .*(__rust_alloc|__rdl_alloc|std..rt|std..panicking)' | head -3 | grep -q . ; then
  echo "error: the no_std staticlib references std or alloc" >&2
  exit 1
fi
cc -O2 -o "$out/check" crates/xrudder-nostd-check/main.c "$lib" -lm
"$out/check"
