#!/usr/bin/env bash
# Build the C ABI in release and install it:
#   scripts/install-ffi.sh PREFIX
# puts libxrudder_ffi.a and libxrudder_ffi.so in PREFIX/lib and xrudder.h in PREFIX/include.
# Link a C program against the static library with
#   cc prog.c -IPREFIX/include PREFIX/lib/libxrudder_ffi.a -lpthread -ldl -lm
# (the native libraries Rust's std needs on Linux; `cargo rustc -p xrudder-ffi --release
# --crate-type staticlib -- --print native-static-libs` lists them for another target), or
# against the shared one with -LPREFIX/lib -lxrudder_ffi.
set -euo pipefail
if [ $# -ne 1 ]; then
  echo "usage: $0 PREFIX" >&2
  exit 2
fi
prefix=$1
cd "$(dirname "$0")/.."
cargo build --release -p xrudder-ffi
target=${CARGO_TARGET_DIR:-target}
mkdir -p "$prefix/lib" "$prefix/include"
install -m 644 "$target/release/libxrudder_ffi.a" "$prefix/lib/"
install -m 755 "$target/release/libxrudder_ffi.so" "$prefix/lib/"
install -m 644 crates/xrudder-ffi/include/xrudder.h "$prefix/include/"
echo "installed $prefix/lib/libxrudder_ffi.a, $prefix/lib/libxrudder_ffi.so, $prefix/include/xrudder.h"
