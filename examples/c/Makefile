# The C example against the static C ABI library. From the repository root:
#   cargo build --release -p xrudder-ffi && make -C examples/c
# or against an installed copy (scripts/install-ffi.sh PREFIX):
#   make -C examples/c XR_INCLUDE=PREFIX/include XR_LIB=PREFIX/lib/libxrudder_ffi.a
ROOT ?= ../..
XR_INCLUDE ?= $(ROOT)/crates/xrudder-ffi/include
XR_LIB ?= $(ROOT)/target/release/libxrudder_ffi.a
OUT ?= $(ROOT)/target/c-example
CC ?= cc
CFLAGS ?= -std=c99 -O2 -Wall -Wextra -Werror -pedantic
# What Rust's std needs from the system on Linux (cargo rustc --print native-static-libs).
LDLIBS ?= -lpthread -ldl -lm

$(OUT)/replay: replay.c $(XR_INCLUDE)/xrudder.h $(XR_LIB)
	mkdir -p $(OUT)
	$(CC) $(CFLAGS) -I$(XR_INCLUDE) -o $@ replay.c $(XR_LIB) $(LDLIBS)

.PHONY: clean
clean:
	rm -f $(OUT)/replay
