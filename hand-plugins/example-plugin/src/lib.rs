//! An example hand plugin: a planar two-finger gripper, built as a `cdylib` and loaded by synhand
//! at run time through the C ABI of `synhand-hand-abi`.
//!
//! Each finger has a proximal joint (its own actuator) and a distal joint coupled to it:
//! `q_distal = coupling · q_proximal`. The fingers stand along +z at `y = ±width/2` and close
//! toward each other. Kinematics are closed-form, computed here in the plugin.
//!
//! Config (the `config` table of the hand section, received as JSON):
//! `finger_length = [l1, l2]` (m, default [0.05, 0.04]), `width` (m, default 0.06),
//! `coupling` (default 0.8). Unknown keys make `create` fail with a message.

use std::ffi::{c_char, c_void, CStr};
use synhand_hand_abi as abi;

struct Gripper {
    l1: f64,
    l2: f64,
    width: f64,
    coupling: f64,
}

const NAME: &CStr = c"example-gripper";
const ACTUATORS: [&CStr; 2] = [c"left_proximal", c"right_proximal"];
const JOINTS: [&CStr; 4] = [
    c"left_proximal",
    c"left_distal",
    c"right_proximal",
    c"right_distal",
];
const TIPS: [&CStr; 2] = [c"left_tip", c"right_tip"];
const LINKS: [&CStr; 2] = [c"left_distal_link", c"right_distal_link"];

impl Gripper {
    /// Finger `f` (0 left at +y closing toward −y, 1 right at −y closing toward +y).
    fn side(f: usize) -> f64 {
        if f == 0 {
            -1.0
        } else {
            1.0
        }
    }
    fn tip(&self, f: usize, q1: f64) -> [f64; 3] {
        let s = Self::side(f);
        let q12 = q1 + self.coupling * q1;
        let y0 = -s * self.width / 2.0;
        [
            0.0,
            y0 + s * (self.l1 * q1.sin() + self.l2 * q12.sin()),
            self.l1 * q1.cos() + self.l2 * q12.cos(),
        ]
    }
    fn dtip(&self, f: usize, q1: f64) -> [f64; 3] {
        let s = Self::side(f);
        let k = 1.0 + self.coupling;
        let q12 = k * q1;
        [
            0.0,
            s * (self.l1 * q1.cos() + k * self.l2 * q12.cos()),
            -(self.l1 * q1.sin() + k * self.l2 * q12.sin()),
        ]
    }
}

unsafe extern "C" fn create(
    config: *const c_char,
    err: *mut c_char,
    err_len: usize,
) -> *mut c_void {
    let mut out: *mut c_void = std::ptr::null_mut();
    abi::guard(|| {
        let text = if config.is_null() {
            "{}"
        } else {
            CStr::from_ptr(config).to_str().unwrap_or("")
        };
        let v: serde_json::Value = match serde_json::from_str(text) {
            Ok(v) => v,
            Err(e) => {
                abi::write_error(err, err_len, &format!("config is not JSON: {e}"));
                return abi::ERR_ARGUMENT;
            }
        };
        let mut g = Gripper {
            l1: 0.05,
            l2: 0.04,
            width: 0.06,
            coupling: 0.8,
        };
        if let Some(obj) = v.as_object() {
            for (k, val) in obj {
                let ok = match k.as_str() {
                    "finger_length" => match val
                        .as_array()
                        .map(|a| a.iter().filter_map(|x| x.as_f64()).collect::<Vec<_>>())
                    {
                        Some(a) if a.len() == 2 && a.iter().all(|x| *x > 0.0) => {
                            g.l1 = a[0];
                            g.l2 = a[1];
                            true
                        }
                        _ => false,
                    },
                    "width" => val.as_f64().map(|w| g.width = w).is_some(),
                    "coupling" => val.as_f64().map(|c| g.coupling = c).is_some(),
                    _ => {
                        abi::write_error(
                            err,
                            err_len,
                            &format!(
                                "unknown config key `{k}`; expected finger_length, width, coupling"
                            ),
                        );
                        return abi::ERR_ARGUMENT;
                    }
                };
                if !ok {
                    abi::write_error(
                        err,
                        err_len,
                        &format!("config key `{k}` has a bad value: {val}"),
                    );
                    return abi::ERR_ARGUMENT;
                }
            }
        }
        out = Box::into_raw(Box::new(g)) as *mut c_void;
        abi::OK
    });
    out
}

unsafe extern "C" fn destroy(h: *mut c_void) {
    if !h.is_null() {
        abi::guard(|| {
            drop(Box::from_raw(h as *mut Gripper));
            abi::OK
        });
    }
}

unsafe extern "C" fn name(_h: *mut c_void) -> *const c_char {
    NAME.as_ptr()
}
unsafe extern "C" fn n_actuators(_h: *mut c_void) -> usize {
    2
}
unsafe extern "C" fn n_joints(_h: *mut c_void) -> usize {
    4
}
unsafe extern "C" fn n_reference_points(_h: *mut c_void) -> usize {
    2
}

unsafe extern "C" fn actuator(_h: *mut c_void, i: usize, out: *mut abi::Actuator) -> i32 {
    if i >= 2 || out.is_null() {
        return abi::ERR_ARGUMENT;
    }
    *out = abi::Actuator {
        name: ACTUATORS[i].as_ptr(),
        kind: abi::KIND_REVOLUTE,
    };
    abi::OK
}

unsafe extern "C" fn joint(h: *mut c_void, i: usize, out: *mut abi::Joint) -> i32 {
    if i >= 4 || out.is_null() || h.is_null() {
        return abi::ERR_ARGUMENT;
    }
    let g = &*(h as *const Gripper);
    let distal = i % 2 == 1;
    *out = abi::Joint {
        name: JOINTS[i].as_ptr(),
        kind: abi::KIND_REVOLUTE,
        lower: 0.0,
        upper: if distal { 1.2 } else { 1.5 },
        actuator: (i / 2) as u32,
        multiplier: if distal { g.coupling } else { 1.0 },
        offset: 0.0,
    };
    abi::OK
}

unsafe extern "C" fn reference_point(
    _h: *mut c_void,
    i: usize,
    out: *mut abi::ReferencePoint,
) -> i32 {
    if i >= 2 || out.is_null() {
        return abi::ERR_ARGUMENT;
    }
    *out = abi::ReferencePoint {
        name: TIPS[i].as_ptr(),
        link: LINKS[i].as_ptr(),
        offset: [0.0; 3],
    };
    abi::OK
}

unsafe extern "C" fn reference_positions(
    h: *mut c_void,
    q: *const f64,
    n_a: usize,
    out: *mut f64,
    n_out: usize,
) -> i32 {
    abi::guard(|| {
        if h.is_null() || q.is_null() || out.is_null() || n_a != 2 || n_out != 6 {
            return abi::ERR_ARGUMENT;
        }
        let g = &*(h as *const Gripper);
        let q = std::slice::from_raw_parts(q, 2);
        let out = std::slice::from_raw_parts_mut(out, 6);
        for f in 0..2 {
            out[3 * f..3 * f + 3].copy_from_slice(&g.tip(f, q[f]));
        }
        abi::OK
    })
}

unsafe extern "C" fn reference_jacobian(
    h: *mut c_void,
    q: *const f64,
    n_a: usize,
    out: *mut f64,
    rows: usize,
    cols: usize,
    rs: isize,
    cs: isize,
) -> i32 {
    abi::guard(|| {
        if h.is_null() || q.is_null() || out.is_null() || n_a != 2 || rows != 6 || cols != 2 {
            return abi::ERR_ARGUMENT;
        }
        let g = &*(h as *const Gripper);
        let q = std::slice::from_raw_parts(q, 2);
        for r in 0..6 {
            for c in 0..2 {
                let f = r / 3;
                let v = if f == c { g.dtip(f, q[f])[r % 3] } else { 0.0 };
                *out.offset(r as isize * rs + c as isize * cs) = v;
            }
        }
        abi::OK
    })
}

static TABLE: abi::HandVTable = abi::HandVTable {
    abi_version: abi::ABI_VERSION,
    struct_size: std::mem::size_of::<abi::HandVTable>() as u32,
    create,
    destroy,
    name,
    n_actuators,
    n_joints,
    n_reference_points,
    actuator,
    joint,
    reference_point,
    reference_positions,
    reference_jacobian,
};

/// The ABI version this plugin was built for.
#[no_mangle]
pub extern "C" fn synhand_hand_abi_version() -> u32 {
    abi::ABI_VERSION
}

/// The plugin's function table.
#[no_mangle]
pub extern "C" fn synhand_hand_plugin() -> *const abi::HandVTable {
    &TABLE
}
