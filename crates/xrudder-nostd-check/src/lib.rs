//! See Cargo.toml: a `#![no_std]` staticlib that links the core's loader and flight
//! controller, a `design --emit rust` source and the binary export of the same design.
//! `main.c` calls [`xr_nostd_check`] and exits with its result.
#![no_std]

use core::panic::PanicInfo;
use xrudder_core::flight::{FlightController, FlightInput};
use xrudder_core::gains::{ControllerKind, GainSet};

mod emitted {
    include!(env!("XRUDDER_GAINS_RS"));
}

static BYTES: &[u8] = include_bytes!(env!("XRUDDER_GAINS_BIN"));

#[panic_handler]
fn panic(_: &PanicInfo) -> ! {
    loop {}
}

/// The host's precompiled `core` refers to the unwinder's personality routine even with
/// `panic = "abort"` (nothing here unwinds); a firmware target's `core` does not. An empty
/// definition satisfies the host linker.
#[no_mangle]
pub extern "C" fn rust_eh_personality() {}

/// 0 when the binary export loads, equals the emitted `const GAINS` exactly, and every
/// controller in it builds and steps to finite fin commands; a positive code says which
/// check failed (1 load, 2 differ, 10 + k controller k).
#[no_mangle]
pub extern "C" fn xr_nostd_check() -> i32 {
    let Ok(loaded) = GainSet::from_bytes(BYTES) else {
        return 1;
    };
    if loaded != emitted::GAINS {
        return 2;
    }
    let mut input = FlightInput {
        speed_mps: 1.5,
        ..FlightInput::default()
    };
    input.measurement.vertical[3] = 5.0;
    input.reference.depth_m = 6.0;
    input.reference.heading_rad = 1.0;
    for (k, kind) in ControllerKind::ALL.iter().enumerate() {
        if !loaded.has(*kind) {
            continue;
        }
        let Ok(mut f) = FlightController::new(&emitted::GAINS, *kind) else {
            return 10 + k as i32;
        };
        for _ in 0..100 {
            let out = f.update(&input);
            if !out.fins_rad.iter().all(|x| x.is_finite()) {
                return 10 + k as i32;
            }
        }
    }
    0
}
