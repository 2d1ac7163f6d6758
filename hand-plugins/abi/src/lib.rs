//! # synhand-hand-abi
//!
//! The C ABI of hand plugins loaded at run time, mirrored from `include/synhand_hand.h` (the
//! header a C or C++ vendor compiles against). Version [`ABI_VERSION`].
//!
//! A plugin exports two symbols:
//! - [`VERSION_SYMBOL`]: `extern "C" fn() -> u32`, returning [`ABI_VERSION`];
//! - [`PLUGIN_SYMBOL`]: `extern "C" fn() -> *const HandVTable`, a table that lives as long as the
//!   library.
//!
//! Only `#[repr(C)]` data and `extern "C"` functions cross the boundary, never a Rust trait object.
//! Each function returns 0 on success and must not unwind: Rust plugins wrap their bodies in
//! [`guard`], which turns a panic into [`ERR_PANIC`].

use std::ffi::c_char;
use std::os::raw::c_void;

/// The ABI version this crate describes.
pub const ABI_VERSION: u32 = 1;
/// `extern "C" fn() -> u32`.
pub const VERSION_SYMBOL: &[u8] = b"synhand_hand_abi_version";
/// `extern "C" fn() -> *const HandVTable`.
pub const PLUGIN_SYMBOL: &[u8] = b"synhand_hand_plugin";

pub const OK: i32 = 0;
/// A size or index was wrong.
pub const ERR_ARGUMENT: i32 = 1;
/// The plugin panicked (caught at the boundary).
pub const ERR_PANIC: i32 = 2;
/// Any other failure inside the plugin.
pub const ERR_INTERNAL: i32 = 3;

pub const KIND_REVOLUTE: u32 = 0;
pub const KIND_CONTINUOUS: u32 = 1;
pub const KIND_PRISMATIC: u32 = 2;

#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct Joint {
    pub name: *const c_char,
    pub kind: u32,
    pub lower: f64,
    pub upper: f64,
    pub actuator: u32,
    pub multiplier: f64,
    pub offset: f64,
}

#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct Actuator {
    pub name: *const c_char,
    pub kind: u32,
}

#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct ReferencePoint {
    pub name: *const c_char,
    pub link: *const c_char,
    pub offset: [f64; 3],
}

pub type CreateFn = unsafe extern "C" fn(
    config_json: *const c_char,
    err: *mut c_char,
    err_len: usize,
) -> *mut c_void;
pub type DestroyFn = unsafe extern "C" fn(hand: *mut c_void);
pub type NameFn = unsafe extern "C" fn(hand: *mut c_void) -> *const c_char;
pub type CountFn = unsafe extern "C" fn(hand: *mut c_void) -> usize;
pub type ActuatorFn = unsafe extern "C" fn(hand: *mut c_void, i: usize, out: *mut Actuator) -> i32;
pub type JointFn = unsafe extern "C" fn(hand: *mut c_void, i: usize, out: *mut Joint) -> i32;
pub type ReferencePointFn =
    unsafe extern "C" fn(hand: *mut c_void, i: usize, out: *mut ReferencePoint) -> i32;
pub type PositionsFn = unsafe extern "C" fn(
    hand: *mut c_void,
    q_a: *const f64,
    n_a: usize,
    out_xyz: *mut f64,
    n_out: usize,
) -> i32;
/// Element `(r, c)` goes to `out[r * row_stride + c * col_stride]`.
pub type JacobianFn = unsafe extern "C" fn(
    hand: *mut c_void,
    q_a: *const f64,
    n_a: usize,
    out: *mut f64,
    rows: usize,
    cols: usize,
    row_stride: isize,
    col_stride: isize,
) -> i32;

/// The function table a plugin exports.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct HandVTable {
    pub abi_version: u32,
    /// `size_of::<HandVTable>()` as the plugin was compiled.
    pub struct_size: u32,
    pub create: CreateFn,
    pub destroy: DestroyFn,
    pub name: NameFn,
    pub n_actuators: CountFn,
    pub n_joints: CountFn,
    pub n_reference_points: CountFn,
    pub actuator: ActuatorFn,
    pub joint: JointFn,
    pub reference_point: ReferencePointFn,
    pub reference_positions: PositionsFn,
    pub reference_jacobian: JacobianFn,
}

/// Runs `f`, turning a panic into [`ERR_PANIC`]; for the bodies of a Rust plugin's functions.
pub fn guard(f: impl FnOnce() -> i32) -> i32 {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or(ERR_PANIC)
}

/// Writes `msg` NUL-terminated into a C buffer of `len` bytes, truncating.
///
/// # Safety
/// `buf` must be valid for `len` bytes (or null).
pub unsafe fn write_error(buf: *mut c_char, len: usize, msg: &str) {
    if buf.is_null() || len == 0 {
        return;
    }
    let n = msg.len().min(len - 1);
    std::ptr::copy_nonoverlapping(msg.as_ptr() as *const c_char, buf, n);
    *buf.add(n) = 0;
}
