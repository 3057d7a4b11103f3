#!/usr/bin/env bash
# Regenerate the C header of the C ABI, crates/xrudder-ffi/include/xrudder.h, with a pinned
# cbindgen (installed once under target/tools by `cargo install --locked`). A separate step,
# not a build.rs: the default build never runs cbindgen.
#   scripts/ffi-header.sh           regenerate the committed header
#   scripts/ffi-header.sh --check   fail (exit 1, with a diff) if the committed header is stale
set -euo pipefail
cd "$(dirname "$0")/.."

CBINDGEN_VERSION=0.29.4
root=target/tools
bin="$root/bin/cbindgen"
if ! [ -x "$bin" ] || ! "$bin" --version | grep -qx "cbindgen $CBINDGEN_VERSION"; then
  cargo install cbindgen --version "$CBINDGEN_VERSION" --locked --root "$root" --quiet
fi

header=crates/xrudder-ffi/include/xrudder.h
generate() {
  "$bin" --quiet --config crates/xrudder-ffi/cbindgen.toml --crate xrudder-ffi \
    --output "$1" crates/xrudder-ffi
}

case "${1:-}" in
  --check)
    tmp=$(mktemp)
    trap 'rm -f "$tmp"' EXIT
    generate "$tmp"
    if ! diff -u "$header" "$tmp"; then
      echo "error: $header is not what cbindgen $CBINDGEN_VERSION generates; run scripts/ffi-header.sh" >&2
      exit 1
    fi
    echo "$header is current (cbindgen $CBINDGEN_VERSION)"
    ;;
  "")
    generate "$header"
    echo "wrote $header (cbindgen $CBINDGEN_VERSION)"
    ;;
  *)
    echo "usage: $0 [--check]" >&2
    exit 2
    ;;
esac
