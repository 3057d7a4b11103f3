//! The C ABI of the xrudder autopilot: [`xrudder_core::flight::FlightController`] behind plain
//! `#[repr(C)]` structs and `xr_*` functions, for C and C++ autopilots (the header
//! `include/xrudder.h` is generated from this file by cbindgen, `scripts/ffi-header.sh`).
//!
//! # Conventions
//!
//! - Every function that can fail returns an `int32_t` code: [`XR_OK`] (0), a negative gains
//!   loader code (−1 … −10, `xrudder_core::gains::LoadError::code`), or one of this crate's
//!   own (−20 …, [`XR_ERR_NULL`] and the rest). [`xr_error_text`] names each. Results come
//!   back through out-pointers, written only on success (except [`xr_autopilot_create`],
//!   which writes NULL to its out-pointer on a failure).
//! - A NULL or misaligned pointer is an error code, never a dereference. (A dangling or freed
//!   pointer cannot be detected in general; a handle carries a magic word that catches a
//!   pointer to something else and a double free on a best-effort basis.)
//! - Units are in the field names: `_m`, `_mps`, `_rad`, `_radps`, `_s`. NED frame, depth
//!   positive down, heading from north towards east.
//! - Nothing unwinds across the boundary: each body runs inside `std::panic::catch_unwind`, a
//!   panic becomes [`XR_ERR_PANIC`] and the handle is poisoned ([`XR_ERR_POISONED`] from then
//!   on). The core is written not to panic, so this is a backstop. Built with
//!   `panic = "abort"`, a panic ends the process instead (and since Rust 1.81 an unwind that
//!   reached an `extern "C"` boundary would abort too): it never unwinds into C.
//!
//! # Threads
//!
//! A handle is not synchronised: use each handle from one thread at a time (it may move
//! between threads, but calls on it must not overlap; share one only behind your own lock).
//! Different handles share nothing and may run concurrently. [`xr_abi_version`],
//! [`xr_gains_format_version`], [`xr_error_text`] and [`xr_gains_check`] touch no state.
//!
//! # Why std
//!
//! A `no_std` staticlib needs its own `#[panic_handler]`, which would clash with std's in
//! every Rust program that links the rlib (the tests); and the handle is a heap `Box`. The
//! targets of a C ABI here are hosted autopilots (Linux: DUNE, MOOS-IvP, ROS nodes), which have
//! libc; firmware without an allocator uses `xrudder-core` directly (it is `no_std`) or bakes
//! the gains in with `design --emit rust`. The allocation happens in
//! [`xr_autopilot_create`] only; [`xr_autopilot_update`] and the others allocate nothing.

#![deny(missing_docs)]

use core::ffi::c_char;
use std::panic::{catch_unwind, AssertUnwindSafe};

use xrudder_core::allocation::{FinHealth, N_FINS};
use xrudder_core::autopilot::{Measurement, Reference};
use xrudder_core::flight::{FlightController, FlightInput, MissionError, MAX_WAYPOINTS};
use xrudder_core::gains::{ControllerKind, GainSet, LoadError, FORMAT_VERSION};
use xrudder_core::guidance::envelope::Violations;
use xrudder_core::guidance::los::Waypoint;

/// The version of this ABI (structs, functions, codes); `xr_abi_version` returns it. A
/// program compiled against another version's header must not call this library.
pub const XR_ABI_VERSION: u32 = 1;

/// Most waypoints `xr_autopilot_set_waypoints` takes.
pub const XR_MAX_WAYPOINTS: usize = 64;

/// Success.
pub const XR_OK: i32 = 0;
/// A pointer argument is NULL.
pub const XR_ERR_NULL: i32 = -20;
/// A pointer argument is not aligned for its type.
pub const XR_ERR_MISALIGNED: i32 = -21;
/// The controller code is not 0–4 (lqr, l1ac, mrac, pid, smc).
pub const XR_ERR_CONTROLLER: i32 = -22;
/// An argument is out of its range (a flag not 0 or 1, an unknown fin state, a non-finite
/// or out-of-range fin health value, a length past `PTRDIFF_MAX`).
pub const XR_ERR_ARGUMENT: i32 = -23;
/// Fewer than 2 or more than `XR_MAX_WAYPOINTS` waypoints.
pub const XR_ERR_WAYPOINT_COUNT: i32 = -24;
/// A waypoint has a non-finite coordinate or a radius that is not positive.
pub const XR_ERR_WAYPOINT: i32 = -25;
/// The handle is not an autopilot made by `xr_autopilot_create` (or was freed).
pub const XR_ERR_HANDLE: i32 = -26;
/// The call panicked inside the library (a bug); the handle is poisoned.
pub const XR_ERR_PANIC: i32 = -27;
/// An earlier call on this handle panicked; free it and create another.
pub const XR_ERR_POISONED: i32 = -28;

/// Fin state: works as designed.
pub const XR_FIN_HEALTHY: u32 = 0;
/// Fin state: stuck at `xr_fin_health.stuck_angle_rad`.
pub const XR_FIN_STUCK: u32 = 1;
/// Fin state: floating (disconnected), no lift.
pub const XR_FIN_FLOATING: u32 = 2;
/// Fin state: lift times `xr_fin_health.effectiveness`.
pub const XR_FIN_DEGRADED: u32 = 3;

/// Status bit: the measurement was non-finite or outside the gains' plausibility limits;
/// the last command is held and no law saw it.
pub const XR_STATUS_MEASUREMENT_REJECTED: u32 = 1;
/// Status bit: the reference shaper bounded the command (outside the depth range) or kept
/// the last one (not finite).
pub const XR_STATUS_REFERENCE_LIMITED: u32 = 1 << 1;
/// Status bit: the allocation could not deliver the whole demand (a fin at its limit).
pub const XR_STATUS_ALLOCATION_SATURATED: u32 = 1 << 2;
/// Status bit: the depth law's command hit its limit.
pub const XR_STATUS_VERTICAL_SATURATED: u32 = 1 << 3;
/// Status bit: the heading law's command hit its limit.
pub const XR_STATUS_HORIZONTAL_SATURATED: u32 = 1 << 4;
/// Status bit: the roll law's command hit its limit.
pub const XR_STATUS_ROLL_SATURATED: u32 = 1 << 5;
/// Status bit: the depth law held its command (a non-finite input).
pub const XR_STATUS_VERTICAL_INPUT_REJECTED: u32 = 1 << 6;
/// Status bit: the heading law held its command (a non-finite input).
pub const XR_STATUS_HORIZONTAL_INPUT_REJECTED: u32 = 1 << 7;
/// Status bit: the roll law held its command (a non-finite input).
pub const XR_STATUS_ROLL_INPUT_REJECTED: u32 = 1 << 8;
/// Status bit: reference shaping is on; the `shaped_*` fields hold the reference model.
pub const XR_STATUS_SHAPED: u32 = 1 << 9;
/// Status bit: a mission is loaded; `waypoint` is the waypoint it heads for.
pub const XR_STATUS_MISSION: u32 = 1 << 10;
/// Status bit: the mission's last waypoint has been reached.
pub const XR_STATUS_MISSION_COMPLETE: u32 = 1 << 11;
/// Status bit: an envelope criterion is violated now (which: `envelope`).
pub const XR_STATUS_ENVELOPE: u32 = 1 << 12;
/// Status bit: a violated criterion is a loss of control (any but the two "not held" ones).
pub const XR_STATUS_LOSS_OF_CONTROL: u32 = 1 << 13;

/// Envelope bit: |pitch| beyond the limit.
pub const XR_ENVELOPE_PITCH: u32 = 1;
/// Envelope bit: |roll| beyond the limit.
pub const XR_ENVELOPE_ROLL: u32 = 1 << 1;
/// Envelope bit: shallower than the envelope's minimum depth.
pub const XR_ENVELOPE_SHALLOW: u32 = 1 << 2;
/// Envelope bit: above the surface (depth < 0).
pub const XR_ENVELOPE_SURFACE: u32 = 1 << 3;
/// Envelope bit: deeper than the rated depth.
pub const XR_ENVELOPE_DEEP: u32 = 1 << 4;
/// Envelope bit: slower than the minimum speed.
pub const XR_ENVELOPE_SLOW: u32 = 1 << 5;
/// Envelope bit: the heading error kept growing for longer than the set time.
pub const XR_ENVELOPE_HEADING_DIVERGING: u32 = 1 << 6;
/// Envelope bit: the depth error kept growing for longer than the set time.
pub const XR_ENVELOPE_DEPTH_DIVERGING: u32 = 1 << 7;
/// Envelope bit: the sample was not finite (also set with a rejected measurement).
pub const XR_ENVELOPE_INVALID: u32 = 1 << 8;
/// Envelope bit: the heading error stayed above its hold limit for the hold time (degraded
/// tracking, not a loss of control).
pub const XR_ENVELOPE_HEADING_NOT_HELD: u32 = 1 << 9;
/// Envelope bit: the depth error stayed above its hold limit for the hold time (degraded
/// tracking, not a loss of control).
pub const XR_ENVELOPE_DEPTH_NOT_HELD: u32 = 1 << 10;

/// An autopilot: one controller built from a gains buffer (opaque to C). Made by
/// `xr_autopilot_create`, released by `xr_autopilot_free`.
pub struct XrAutopilot {
    magic: u64,
    poisoned: bool,
    flight: FlightController,
}

const HANDLE_MAGIC: u64 = 0x7872_7564_6465_7231; // "xrudder1"

/// One call's inputs: the measured (or estimated) state and the commands. NED; angles in
/// rad; the heading may be in any turn (it is unwrapped against the previous call).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct XrInput {
    /// Heave velocity w, m/s (body z, down).
    pub w_mps: f64,
    /// Pitch rate q, rad/s.
    pub q_radps: f64,
    /// Pitch θ, rad (nose up positive).
    pub theta_rad: f64,
    /// Depth ζ, m (down positive).
    pub depth_m: f64,
    /// Sway velocity v, m/s (body y, starboard).
    pub v_mps: f64,
    /// Yaw rate r, rad/s.
    pub r_radps: f64,
    /// Heading ψ, rad (from north towards east).
    pub psi_rad: f64,
    /// Roll rate p, rad/s.
    pub p_radps: f64,
    /// Roll φ, rad (starboard down positive).
    pub phi_rad: f64,
    /// Commanded depth, m (ignored while a mission is loaded).
    pub depth_cmd_m: f64,
    /// Commanded heading, rad (ignored while a mission is loaded).
    pub heading_cmd_rad: f64,
    /// North position, m (used by a mission's line of sight only).
    pub north_m: f64,
    /// East position, m (used by a mission's line of sight only).
    pub east_m: f64,
    /// Speed through the water, m/s, for the envelope's low-speed check (NaN: not measured,
    /// the gains' shaping speed is used).
    pub speed_mps: f64,
    /// Measured fin angles, rad (fins 1–4), for the fault detector, when
    /// `fins_measured_valid` is 1.
    pub fins_measured_rad: [f64; 4],
    /// 1: `fins_measured_rad` holds this call's measurement; 0: no fin measurement.
    pub fins_measured_valid: u32,
}

/// One call's result.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct XrOutput {
    /// The fin commands, rad (fins 1–4): always finite and within the fin limit.
    pub fins_rad: [f64; 4],
    /// The plane laws' virtual rudder demand δr, rad (before allocation).
    pub demand_rudder_rad: f64,
    /// The virtual stern-plane demand δs, rad.
    pub demand_stern_rad: f64,
    /// The virtual roll demand δp, rad.
    pub demand_roll_rad: f64,
    /// What the allocation delivered of δr, rad.
    pub delivered_rudder_rad: f64,
    /// What the allocation delivered of δs, rad.
    pub delivered_stern_rad: f64,
    /// What the allocation delivered of δp, rad.
    pub delivered_roll_rad: f64,
    /// The depth command the laws were given (the input's, or the mission's), m.
    pub depth_ref_m: f64,
    /// The heading command the laws were given, rad.
    pub heading_ref_rad: f64,
    /// The shaped depth reference, m (NaN without shaping, `XR_STATUS_SHAPED`).
    pub shaped_depth_m: f64,
    /// The shaped depth rate, m/s (NaN without shaping).
    pub shaped_depth_rate_mps: f64,
    /// The shaped heading reference, rad, continuous (NaN without shaping).
    pub shaped_heading_rad: f64,
    /// The shaped heading rate, rad/s (NaN without shaping).
    pub shaped_heading_rate_radps: f64,
    /// The pitch that goes with the shaped depth rate, rad (NaN without shaping).
    pub shaped_pitch_rad: f64,
    /// `XR_STATUS_*` bits.
    pub status: u32,
    /// `XR_ENVELOPE_*` bits: the envelope criteria violated now.
    pub envelope: u32,
    /// The waypoint index the mission heads for (0 without a mission).
    pub waypoint: u32,
}

/// The known health of one fin.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct XrFinHealth {
    /// With `XR_FIN_STUCK`: the angle it is stuck at, rad (finite; clamped to the fin
    /// limit). Ignored otherwise.
    pub stuck_angle_rad: f64,
    /// With `XR_FIN_DEGRADED`: the lift factor, 0–1. Ignored otherwise.
    pub effectiveness: f64,
    /// `XR_FIN_HEALTHY`, `XR_FIN_STUCK`, `XR_FIN_FLOATING` or `XR_FIN_DEGRADED`.
    pub state: u32,
}

/// A mission waypoint (NED).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct XrWaypoint {
    /// North, m.
    pub north_m: f64,
    /// East, m.
    pub east_m: f64,
    /// Depth held on the leg towards this waypoint, m.
    pub depth_m: f64,
    /// Acceptance radius, m (> 0).
    pub radius_m: f64,
}

/// NULL and alignment check of a pointer argument.
fn check<T>(p: *const T) -> Result<(), i32> {
    if p.is_null() {
        Err(XR_ERR_NULL)
    } else if !p.is_aligned() {
        Err(XR_ERR_MISALIGNED)
    } else {
        Ok(())
    }
}

/// Run `f`, turning a panic into `XR_ERR_PANIC`.
fn guard(f: impl FnOnce() -> Result<(), i32>) -> i32 {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => XR_OK,
        Ok(Err(code)) => code,
        Err(_) => XR_ERR_PANIC,
    }
}

/// Check the handle and run `f` on it under `guard`; a panic poisons the handle.
///
/// # Safety
/// `h`, if not NULL and aligned, must point to a live handle (or at least readable memory of
/// a handle's size, for the magic check).
unsafe fn with_handle(
    h: *mut XrAutopilot,
    f: impl FnOnce(&mut FlightController) -> Result<(), i32>,
) -> i32 {
    if let Err(c) = check(h) {
        return c;
    }
    // SAFETY: non-NULL and aligned; live by the caller's contract.
    let a = unsafe { &mut *h };
    if a.magic != HANDLE_MAGIC {
        return XR_ERR_HANDLE;
    }
    if a.poisoned {
        return XR_ERR_POISONED;
    }
    let code = guard(|| f(&mut a.flight));
    if code == XR_ERR_PANIC {
        a.poisoned = true;
    }
    code
}

/// The ABI version, `XR_ABI_VERSION`: compare it with the header's before anything else.
#[no_mangle]
pub extern "C" fn xr_abi_version() -> u32 {
    XR_ABI_VERSION
}

/// The gains file format version this library reads.
#[no_mangle]
pub extern "C" fn xr_gains_format_version() -> u32 {
    u32::from(FORMAT_VERSION)
}

/// A static, NUL-terminated English text for a code of this library (never NULL; an unknown
/// code gives "unknown error code").
#[no_mangle]
pub extern "C" fn xr_error_text(code: i32) -> *const c_char {
    let s: &'static core::ffi::CStr = match code {
        XR_OK => c"ok",
        -1 => c"gains: truncated or over-long (the length in its header does not match)",
        -2 => c"gains: not an xrudder gains file (wrong magic bytes)",
        -3 => c"gains: a format version this library does not read",
        -4 => c"gains: corrupted (the CRC-32 does not match)",
        -5 => c"gains: written for another number of fins",
        -6 => c"gains: a non-finite value",
        -7 => c"gains: an invalid value (out of range, or a part that does not build)",
        -8 => c"gains: the payload is longer than its fields",
        -9 => c"gains: the controller asked for is not in this file",
        -10 => c"gains: the output buffer is too small",
        XR_ERR_NULL => c"a pointer argument is NULL",
        XR_ERR_MISALIGNED => c"a pointer argument is misaligned for its type",
        XR_ERR_CONTROLLER => c"unknown controller code (0 lqr, 1 l1ac, 2 mrac, 3 pid, 4 smc)",
        XR_ERR_ARGUMENT => c"an argument is out of its range",
        XR_ERR_WAYPOINT_COUNT => c"a mission needs 2 to 64 waypoints",
        XR_ERR_WAYPOINT => c"a waypoint is not finite or its radius is not positive",
        XR_ERR_HANDLE => c"not an autopilot handle (or one already freed)",
        XR_ERR_PANIC => c"internal error (a panic was caught); the handle is poisoned",
        XR_ERR_POISONED => c"the handle is poisoned by an earlier internal error",
        _ => c"unknown error code",
    };
    s.as_ptr()
}

/// The gains buffer as a slice, after the pointer and length checks.
///
/// # Safety
/// `gains` must point to `len` readable bytes if it is not NULL.
unsafe fn gains_slice<'a>(gains: *const u8, len: usize) -> Result<&'a [u8], i32> {
    check(gains)?;
    if len > isize::MAX as usize {
        return Err(XR_ERR_ARGUMENT);
    }
    // SAFETY: non-NULL, u8 is always aligned, `len` readable bytes by the caller's contract.
    Ok(unsafe { core::slice::from_raw_parts(gains, len) })
}

struct TextBuf<'a> {
    out: &'a mut [u8],
    at: usize,
}

impl core::fmt::Write for TextBuf<'_> {
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        // Keep one byte for the NUL; cut silently (the text is for people).
        for &b in s.as_bytes() {
            if self.at + 1 < self.out.len() {
                self.out[self.at] = b;
                self.at += 1;
            }
        }
        Ok(())
    }
}

/// Check a gains buffer without making an autopilot: 0 if it loads, else the loader's code.
/// If `text` is not NULL, the loader's full message (naming the field, e.g. "a non-finite
/// value in LqrGains.k"; "ok" on success) is written there, NUL-terminated and cut to
/// `text_len` bytes.
///
/// # Safety
/// `gains` must point to `len` readable bytes; `text`, if not NULL, to `text_len` writable
/// bytes.
#[no_mangle]
pub unsafe extern "C" fn xr_gains_check(
    gains: *const u8,
    len: usize,
    text: *mut c_char,
    text_len: usize,
) -> i32 {
    guard(|| {
        // SAFETY: by the caller's contract.
        let bytes = unsafe { gains_slice(gains, len) }?;
        let result = GainSet::from_bytes(bytes);
        if !text.is_null() && text_len > 0 && text_len <= isize::MAX as usize {
            // SAFETY: `text_len` writable bytes by the caller's contract; c_char is a byte.
            let out = unsafe { core::slice::from_raw_parts_mut(text.cast::<u8>(), text_len) };
            let mut w = TextBuf { out, at: 0 };
            let _ = match &result {
                Ok(_) => core::fmt::Write::write_str(&mut w, "ok"),
                Err(e) => core::fmt::write(&mut w, format_args!("{e}")),
            };
            let at = w.at;
            w.out[at] = 0;
        }
        result.map(|_| ()).map_err(|e| e.code())
    })
}

/// Make an autopilot: load and check the gains buffer (`design --export`'s file, all of it),
/// build controller `controller` (0 lqr, 1 l1ac, 2 mrac, 3 pid, 4 smc) and write the new
/// handle to `*out`. On any failure `*out` is set to NULL (when `out` itself is usable) and
/// the code says why: a loader code (−1 … −10; −9 when that controller was not designed into
/// the file), `XR_ERR_CONTROLLER`, `XR_ERR_NULL`, `XR_ERR_MISALIGNED`. The only function
/// that allocates.
///
/// # Safety
/// `gains` must point to `len` readable bytes; `out` to a writable `xr_autopilot *`.
#[no_mangle]
pub unsafe extern "C" fn xr_autopilot_create(
    gains: *const u8,
    len: usize,
    controller: u32,
    out: *mut *mut XrAutopilot,
) -> i32 {
    if let Err(c) = check(out) {
        return c;
    }
    // SAFETY: non-NULL and aligned, writable by the caller's contract.
    unsafe { out.write(core::ptr::null_mut()) };
    guard(|| {
        // SAFETY: by the caller's contract.
        let bytes = unsafe { gains_slice(gains, len) }?;
        let kind = *ControllerKind::ALL
            .get(controller as usize)
            .ok_or(XR_ERR_CONTROLLER)?;
        let g = GainSet::from_bytes(bytes).map_err(|e| e.code())?;
        let flight = FlightController::new(&g, kind).map_err(|e: LoadError| e.code())?;
        let h = Box::into_raw(Box::new(XrAutopilot {
            magic: HANDLE_MAGIC,
            poisoned: false,
            flight,
        }));
        // SAFETY: checked above.
        unsafe { out.write(h) };
        Ok(())
    })
}

/// Release an autopilot. NULL is accepted and does nothing (returns 0); a pointer that is
/// not a live handle gives `XR_ERR_HANDLE` where the magic word shows it.
///
/// # Safety
/// `h` must be NULL or a handle from `xr_autopilot_create` not yet freed; it must not be
/// used afterwards.
#[no_mangle]
pub unsafe extern "C" fn xr_autopilot_free(h: *mut XrAutopilot) -> i32 {
    if h.is_null() {
        return XR_OK;
    }
    if !h.is_aligned() {
        return XR_ERR_MISALIGNED;
    }
    guard(|| {
        // SAFETY: non-NULL, aligned, a live handle by the caller's contract.
        let a = unsafe { &mut *h };
        if a.magic != HANDLE_MAGIC {
            return Err(XR_ERR_HANDLE);
        }
        a.magic = 0;
        // SAFETY: made by Box::into_raw in xr_autopilot_create, freed once (magic cleared).
        drop(unsafe { Box::from_raw(h) });
        Ok(())
    })
}

/// The period to call `xr_autopilot_update` at, s, into `*period_s` (the control period,
/// or a fraction of it for the L1AC, which adapts faster).
///
/// # Safety
/// `h` must be a live handle; `period_s` a writable `double`.
#[no_mangle]
pub unsafe extern "C" fn xr_autopilot_call_period_s(
    h: *mut XrAutopilot,
    period_s: *mut f64,
) -> i32 {
    if let Err(c) = check(period_s) {
        return c;
    }
    // SAFETY: by the caller's contract.
    unsafe {
        with_handle(h, |f| {
            period_s.write(f.call_period_s());
            Ok(())
        })
    }
}

fn status_bits(o: &xrudder_core::flight::FlightOutput, mission: bool) -> u32 {
    let s = &o.status;
    let bit = |on: bool, b: u32| if on { b } else { 0 };
    bit(s.measurement_rejected, XR_STATUS_MEASUREMENT_REJECTED)
        | bit(s.reference_limited, XR_STATUS_REFERENCE_LIMITED)
        | bit(s.allocation_saturated, XR_STATUS_ALLOCATION_SATURATED)
        | bit(s.vertical.saturated, XR_STATUS_VERTICAL_SATURATED)
        | bit(s.horizontal.saturated, XR_STATUS_HORIZONTAL_SATURATED)
        | bit(s.roll.saturated, XR_STATUS_ROLL_SATURATED)
        | bit(s.vertical.input_rejected, XR_STATUS_VERTICAL_INPUT_REJECTED)
        | bit(
            s.horizontal.input_rejected,
            XR_STATUS_HORIZONTAL_INPUT_REJECTED,
        )
        | bit(s.roll.input_rejected, XR_STATUS_ROLL_INPUT_REJECTED)
        | bit(o.shaped.is_some(), XR_STATUS_SHAPED)
        | bit(mission, XR_STATUS_MISSION)
        | bit(o.mission_complete, XR_STATUS_MISSION_COMPLETE)
        | bit(!o.envelope.is_empty(), XR_STATUS_ENVELOPE)
        | bit(o.envelope.is_loss(), XR_STATUS_LOSS_OF_CONTROL)
}

/// The core's input from the C struct.
fn flight_input(i: &XrInput) -> Result<FlightInput, i32> {
    let fins_measured_rad = match i.fins_measured_valid {
        0 => None,
        1 => Some(i.fins_measured_rad),
        _ => return Err(XR_ERR_ARGUMENT),
    };
    let mut measurement = Measurement::default();
    measurement.vertical[0] = i.w_mps;
    measurement.vertical[1] = i.q_radps;
    measurement.vertical[2] = i.theta_rad;
    measurement.vertical[3] = i.depth_m;
    measurement.horizontal[0] = i.v_mps;
    measurement.horizontal[1] = i.r_radps;
    measurement.horizontal[2] = i.psi_rad;
    measurement.roll[0] = i.p_radps;
    measurement.roll[1] = i.phi_rad;
    Ok(FlightInput {
        measurement,
        reference: Reference {
            depth_m: i.depth_cmd_m,
            heading_rad: i.heading_cmd_rad,
        },
        north_m: i.north_m,
        east_m: i.east_m,
        speed_mps: i.speed_mps,
        fins_measured_rad,
    })
}

/// One autopilot call (every `xr_autopilot_call_period_s`): `*input` in, `*output` out.
/// A non-finite or implausible measurement is not an error: the last command is held (trim
/// before the first accepted one) and `XR_STATUS_MEASUREMENT_REJECTED` is set. Errors:
/// NULL or misaligned pointers, `fins_measured_valid` not 0 or 1 (`XR_ERR_ARGUMENT`); then
/// `*output` is not written and the autopilot did not step.
///
/// # Safety
/// `h` must be a live handle; `input` a readable `xr_input`; `output` a writable
/// `xr_output`.
#[no_mangle]
pub unsafe extern "C" fn xr_autopilot_update(
    h: *mut XrAutopilot,
    input: *const XrInput,
    output: *mut XrOutput,
) -> i32 {
    if let Err(c) = check(input).and_then(|_| check(output)) {
        return c;
    }
    // SAFETY: by the caller's contract.
    unsafe {
        with_handle(h, |f| {
            // SAFETY: non-NULL, aligned; any bit pattern is a valid XrInput.
            let i = flight_input(&*input)?;
            let o = f.update(&i);
            let mission = !f.waypoints().is_empty();
            let nan = f64::NAN;
            let s = o.shaped;
            output.write(XrOutput {
                fins_rad: o.fins_rad,
                demand_rudder_rad: o.demand.rudder,
                demand_stern_rad: o.demand.stern,
                demand_roll_rad: o.demand.roll,
                delivered_rudder_rad: o.delivered.rudder,
                delivered_stern_rad: o.delivered.stern,
                delivered_roll_rad: o.delivered.roll,
                depth_ref_m: o.reference.depth_m,
                heading_ref_rad: o.reference.heading_rad,
                shaped_depth_m: s.map_or(nan, |s| s.depth_m),
                shaped_depth_rate_mps: s.map_or(nan, |s| s.depth_rate_mps),
                shaped_heading_rad: s.map_or(nan, |s| s.heading_rad),
                shaped_heading_rate_radps: s.map_or(nan, |s| s.heading_rate_radps),
                shaped_pitch_rad: s.map_or(nan, |s| s.pitch_rad),
                status: status_bits(&o, mission),
                envelope: u32::from(o.envelope.0),
                waypoint: o.waypoint as u32,
            });
            Ok(())
        })
    }
}

/// Fly a mission: the line of sight along `waypoints[0..n]` (2 to `XR_MAX_WAYPOINTS`, from
/// the first towards the last) gives the depth and heading commands from the next call on,
/// in place of the input's. Refused: `XR_ERR_WAYPOINT_COUNT`, `XR_ERR_WAYPOINT` (the
/// mission in use, if any, is kept).
///
/// # Safety
/// `h` must be a live handle; `waypoints` must point to `n` readable `xr_waypoint`s.
#[no_mangle]
pub unsafe extern "C" fn xr_autopilot_set_waypoints(
    h: *mut XrAutopilot,
    waypoints: *const XrWaypoint,
    n: usize,
) -> i32 {
    if let Err(c) = check(waypoints) {
        return c;
    }
    // SAFETY: by the caller's contract.
    unsafe {
        with_handle(h, |f| {
            if !(2..=XR_MAX_WAYPOINTS).contains(&n) {
                return Err(XR_ERR_WAYPOINT_COUNT);
            }
            // SAFETY: non-NULL, aligned, `n` readable waypoints (n ≤ 64).
            let given = core::slice::from_raw_parts(waypoints, n);
            let mut w = [Waypoint {
                north_m: 0.0,
                east_m: 0.0,
                depth_m: 0.0,
                radius_m: 1.0,
            }; MAX_WAYPOINTS];
            for (d, s) in w.iter_mut().zip(given) {
                *d = Waypoint {
                    north_m: s.north_m,
                    east_m: s.east_m,
                    depth_m: s.depth_m,
                    radius_m: s.radius_m,
                };
            }
            f.set_waypoints(&w[..n]).map_err(|e| match e {
                MissionError::Count => XR_ERR_WAYPOINT_COUNT,
                MissionError::Waypoint(_) => XR_ERR_WAYPOINT,
            })
        })
    }
}

/// Drop the mission: the input's depth and heading commands are flown again.
///
/// # Safety
/// `h` must be a live handle.
#[no_mangle]
pub unsafe extern "C" fn xr_autopilot_clear_waypoints(h: *mut XrAutopilot) -> i32 {
    // SAFETY: by the caller's contract.
    unsafe {
        with_handle(h, |f| {
            f.clear_waypoints();
            Ok(())
        })
    }
}

/// The core's fin health from the C struct.
fn fin_health(h: &XrFinHealth) -> Result<FinHealth, i32> {
    match h.state {
        XR_FIN_HEALTHY => Ok(FinHealth::Healthy),
        XR_FIN_STUCK if h.stuck_angle_rad.is_finite() => Ok(FinHealth::Stuck(h.stuck_angle_rad)),
        XR_FIN_FLOATING => Ok(FinHealth::Floating),
        XR_FIN_DEGRADED if (0.0..=1.0).contains(&h.effectiveness) => {
            Ok(FinHealth::Degraded(h.effectiveness))
        }
        _ => Err(XR_ERR_ARGUMENT),
    }
}

/// Declare the health of the four fins known (from the vehicle's diagnostics): `health[0..4]`
/// for fins 1–4. An unknown state, a non-finite stuck angle or an effectiveness outside 0–1
/// is `XR_ERR_ARGUMENT` and nothing changes.
///
/// # Safety
/// `h` must be a live handle; `health` must point to 4 readable `xr_fin_health`s.
#[no_mangle]
pub unsafe extern "C" fn xr_autopilot_set_fin_health(
    h: *mut XrAutopilot,
    health: *const XrFinHealth,
) -> i32 {
    if let Err(c) = check(health) {
        return c;
    }
    // SAFETY: by the caller's contract.
    unsafe {
        with_handle(h, |f| {
            // SAFETY: non-NULL, aligned, 4 readable entries.
            let given = core::slice::from_raw_parts(health, N_FINS);
            let mut hs = [FinHealth::Healthy; N_FINS];
            for (d, s) in hs.iter_mut().zip(given) {
                *d = fin_health(s)?;
            }
            f.set_fin_health(hs);
            Ok(())
        })
    }
}

/// Start again: every law's state, the reference shaper, the mission's progress (the
/// waypoints stay loaded) and the envelope monitor. The fin health stays declared.
///
/// # Safety
/// `h` must be a live handle.
#[no_mangle]
pub unsafe extern "C" fn xr_autopilot_reset(h: *mut XrAutopilot) -> i32 {
    // SAFETY: by the caller's contract.
    unsafe {
        with_handle(h, |f| {
            f.reset();
            Ok(())
        })
    }
}

// The envelope bits are the core's.
const _: () = {
    assert!(XR_ENVELOPE_PITCH == Violations::PITCH.0 as u32);
    assert!(XR_ENVELOPE_ROLL == Violations::ROLL.0 as u32);
    assert!(XR_ENVELOPE_SHALLOW == Violations::SHALLOW.0 as u32);
    assert!(XR_ENVELOPE_SURFACE == Violations::SURFACE.0 as u32);
    assert!(XR_ENVELOPE_DEEP == Violations::DEEP.0 as u32);
    assert!(XR_ENVELOPE_SLOW == Violations::SLOW.0 as u32);
    assert!(XR_ENVELOPE_HEADING_DIVERGING == Violations::HEADING_DIVERGING.0 as u32);
    assert!(XR_ENVELOPE_DEPTH_DIVERGING == Violations::DEPTH_DIVERGING.0 as u32);
    assert!(XR_ENVELOPE_INVALID == Violations::INVALID.0 as u32);
    assert!(XR_ENVELOPE_HEADING_NOT_HELD == Violations::HEADING_NOT_HELD.0 as u32);
    assert!(XR_ENVELOPE_DEPTH_NOT_HELD == Violations::DEPTH_NOT_HELD.0 as u32);
    assert!(XR_MAX_WAYPOINTS == MAX_WAYPOINTS);
    assert!(N_FINS == 4);
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_becomes_a_code_and_poisons_the_handle() {
        assert_eq!(guard(|| panic!("a test panic")), XR_ERR_PANIC);
        let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../../scenarios/paper-heading.toml");
        let scn = xrudder::sim::scenario::Scenario::from_file(&path, None).expect("loads");
        let d = xrudder::sim::controllers::ControllerDesigns::new(&scn, &[ControllerKind::Lqr]);
        let g =
            xrudder::sim::controllers::gain_set_of(&scn, d.get(ControllerKind::Lqr).expect("LQR"));
        let bytes = xrudder::sim::gains::to_bytes(&g);
        let mut h = core::ptr::null_mut();
        unsafe {
            assert_eq!(
                xr_autopilot_create(bytes.as_ptr(), bytes.len(), 0, &mut h),
                XR_OK
            );
            assert_eq!(with_handle(h, |_| panic!("a test panic")), XR_ERR_PANIC);
            assert_eq!(xr_autopilot_reset(h), XR_ERR_POISONED);
            let i = XrInput::default();
            let mut o = XrOutput::default();
            assert_eq!(xr_autopilot_update(h, &i, &mut o), XR_ERR_POISONED);
            assert_eq!(xr_autopilot_free(h), XR_OK, "a poisoned handle is freed");
        }
    }
}
