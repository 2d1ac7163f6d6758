//! # synhand-hand-dynamic
//!
//! Hands loaded from shared libraries named in the config, through the C ABI of
//! [`synhand_hand_abi`] (header: `hand-plugins/abi/include/synhand_hand.h`).
//!
//! ```toml
//! [target]
//! hand = "dynamic"
//! library = "target/release/libsynhand_example_hand.so"   # relative to the config file
//! config = { finger_length = 0.06 }                        # passed to the plugin as JSON
//! ```
//!
//! Safety rules kept here:
//! - only `#[repr(C)]` data and `extern "C"` functions cross the boundary;
//! - the ABI version is checked through its own symbol before the table is read, and the table's
//!   size is checked against the host's;
//! - a [`DynamicHand`] holds the library (`Arc<Library>`) and destroys its handle before letting it
//!   go, so a library is never unloaded while anything from it is alive;
//! - every description the plugin gives is copied and checked (names, indices, limits) at load;
//! - errors are values: a missing file, a library that is not a synhand plugin, a missing symbol,
//!   a wrong ABI version, a failing `create` each give a [`HandError::Plugin`] naming the library.

use libloading::Library;
use nalgebra::Point3;
use serde::{Deserialize, Serialize};
use std::ffi::{c_char, c_void, CStr, CString};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use synhand_core::error::HandError;
use synhand_core::hand::{actuator_limits, check_jacobian_args, check_positions_args};
use synhand_core::registry::{HandContext, Plugin, Registry};
use synhand_core::{ActuatorInfo, Coupling, HandKinematics, JointInfo, JointKind, ReferencePoint};
use synhand_hand_abi as abi;

/// A hand implemented by a shared library.
pub struct DynamicHand {
    vtable: abi::HandVTable,
    handle: *mut c_void,
    name: String,
    joints: Vec<JointInfo>,
    actuators: Vec<ActuatorInfo>,
    reference_points: Vec<ReferencePoint>,
    library_path: PathBuf,
    // Declared last and released after `handle` is destroyed (see Drop).
    library: Arc<Library>,
}

// The ABI requires the query and kinematics functions to be callable from any thread at once on
// one handle (see the header); `create`/`destroy` are only called here, once each.
unsafe impl Send for DynamicHand {}
unsafe impl Sync for DynamicHand {}

impl Drop for DynamicHand {
    fn drop(&mut self) {
        if !self.handle.is_null() {
            // SAFETY: the handle came from this table's `create` and is destroyed once; the library
            // is still loaded (we hold an Arc to it).
            unsafe { (self.vtable.destroy)(self.handle) };
            self.handle = std::ptr::null_mut();
        }
        let _ = &self.library;
    }
}

fn perr(lib: &Path, message: impl Into<String>) -> HandError {
    HandError::Plugin {
        library: lib.to_path_buf(),
        message: message.into(),
    }
}

unsafe fn c_string(lib: &Path, p: *const c_char, what: &str) -> Result<String, HandError> {
    if p.is_null() {
        return Err(perr(lib, format!("{what} is a null string")));
    }
    CStr::from_ptr(p)
        .to_str()
        .map(|s| s.to_string())
        .map_err(|_| perr(lib, format!("{what} is not UTF-8")))
}

fn kind(lib: &Path, k: u32, what: &str) -> Result<JointKind, HandError> {
    match k {
        abi::KIND_REVOLUTE => Ok(JointKind::Revolute),
        abi::KIND_CONTINUOUS => Ok(JointKind::Continuous),
        abi::KIND_PRISMATIC => Ok(JointKind::Prismatic),
        other => Err(perr(lib, format!("{what} has joint kind {other}; expected 0 (revolute), 1 (continuous) or 2 (prismatic)"))),
    }
}

impl DynamicHand {
    /// Loads the library at `path` and creates a hand with `config` (any JSON value).
    pub fn load(path: &Path, config: &serde_json::Value) -> Result<Self, HandError> {
        if !path.exists() {
            return Err(perr(path, "no such file"));
        }
        // SAFETY: loading a library runs its initialisers; that is the contract of a plugin.
        let library = unsafe { Library::new(path) }
            .map_err(|e| perr(path, format!("cannot be loaded as a shared library: {e}")))?;
        let library = Arc::new(library);
        // SAFETY: the symbol's type is fixed by the ABI; it is only called if present.
        let version = unsafe {
            let f = library
                .get::<unsafe extern "C" fn() -> u32>(abi::VERSION_SYMBOL)
                .map_err(|_| {
                    perr(
                        path,
                        "not a synhand hand plugin: it does not export `synhand_hand_abi_version`",
                    )
                })?;
            f()
        };
        if version != abi::ABI_VERSION {
            return Err(perr(
                path,
                format!("plugin ABI version {version}, but this synhand speaks version {}; rebuild the plugin against synhand_hand.h version {}", abi::ABI_VERSION, abi::ABI_VERSION),
            ));
        }
        // SAFETY: as above; the version matched, so the table has the layout of this crate.
        let table = unsafe {
            let f = library
                .get::<unsafe extern "C" fn() -> *const abi::HandVTable>(abi::PLUGIN_SYMBOL)
                .map_err(|_| {
                    perr(
                        path,
                        "missing symbol `synhand_hand_plugin` (a version-1 plugin must export it)",
                    )
                })?;
            f()
        };
        if table.is_null() {
            return Err(perr(path, "`synhand_hand_plugin` returned a null table"));
        }
        // SAFETY: non-null and of the agreed layout; we only read the first two fields before the size check.
        let (abi_version, size) = unsafe { ((*table).abi_version, (*table).struct_size) };
        if abi_version != abi::ABI_VERSION
            || size as usize != std::mem::size_of::<abi::HandVTable>()
        {
            return Err(perr(
                path,
                format!(
                    "the function table says ABI {abi_version} with size {size}, expected ABI {} with size {}",
                    abi::ABI_VERSION,
                    std::mem::size_of::<abi::HandVTable>()
                ),
            ));
        }
        let vtable = unsafe { *table };
        let cfg = CString::new(config.to_string())
            .map_err(|_| perr(path, "the config holds a NUL byte"))?;
        let mut err = vec![0 as c_char; 1024];
        // SAFETY: valid NUL-terminated config, a writable error buffer of the given length.
        let handle = unsafe { (vtable.create)(cfg.as_ptr(), err.as_mut_ptr(), err.len()) };
        if handle.is_null() {
            // The plugin may fill the whole buffer without a terminating NUL: read at most
            // its length, never past it.
            let bytes: Vec<u8> = err.iter().map(|&c| c as u8).collect();
            let end = bytes.iter().position(|&b| b == 0).unwrap_or(bytes.len());
            let msg = String::from_utf8_lossy(&bytes[..end]).into_owned();
            return Err(perr(
                path,
                format!(
                    "the plugin refused to create a hand: {}",
                    if msg.is_empty() { "(no message)" } else { &msg }
                ),
            ));
        }
        let mut hand = DynamicHand {
            vtable,
            handle,
            name: String::new(),
            joints: Vec::new(),
            actuators: Vec::new(),
            reference_points: Vec::new(),
            library_path: path.to_path_buf(),
            library,
        };
        // On error from here on, `hand` is dropped and destroys its handle first.
        hand.describe()?;
        Ok(hand)
    }

    fn describe(&mut self) -> Result<(), HandError> {
        let p = self.library_path.clone();
        let v = self.vtable;
        let h = self.handle;
        unsafe {
            self.name = c_string(&p, (v.name)(h), "the hand name")?;
            let na = (v.n_actuators)(h);
            let nj = (v.n_joints)(h);
            let nr = (v.n_reference_points)(h);
            if na == 0 || nj < na || na > 1024 || nj > 4096 || nr > 1024 {
                return Err(perr(
                    &p,
                    format!(
                        "implausible sizes: {na} actuators, {nj} joints, {nr} reference points"
                    ),
                ));
            }
            let mut act_kinds = Vec::with_capacity(na);
            for i in 0..na {
                let mut a = abi::Actuator {
                    name: std::ptr::null(),
                    kind: 0,
                };
                if (v.actuator)(h, i, &mut a) != abi::OK {
                    return Err(perr(&p, format!("actuator({i}) failed")));
                }
                act_kinds.push((
                    c_string(&p, a.name, &format!("actuator {i}'s name"))?,
                    kind(&p, a.kind, &format!("actuator {i}"))?,
                ));
            }
            for i in 0..nj {
                let mut j = abi::Joint {
                    name: std::ptr::null(),
                    kind: 0,
                    lower: 0.0,
                    upper: 0.0,
                    actuator: 0,
                    multiplier: 1.0,
                    offset: 0.0,
                };
                if (v.joint)(h, i, &mut j) != abi::OK {
                    return Err(perr(&p, format!("joint({i}) failed")));
                }
                let name = c_string(&p, j.name, &format!("joint {i}'s name"))?;
                let k = kind(&p, j.kind, &format!("joint `{name}`"))?;
                if j.actuator as usize >= na {
                    return Err(perr(
                        &p,
                        format!(
                            "joint `{name}` is driven by actuator {}, but there are {na}",
                            j.actuator
                        ),
                    ));
                }
                let limits = if k == JointKind::Continuous {
                    [f64::NEG_INFINITY, f64::INFINITY]
                } else {
                    [j.lower, j.upper]
                };
                if k != JointKind::Continuous
                    && !(limits[0].is_finite() && limits[1].is_finite() && limits[0] <= limits[1])
                {
                    return Err(perr(
                        &p,
                        format!("joint `{name}` has limits [{}, {}]", limits[0], limits[1]),
                    ));
                }
                let coupling = Coupling {
                    actuator: j.actuator as usize,
                    multiplier: j.multiplier,
                    offset: j.offset,
                };
                let mimic = act_kinds[j.actuator as usize].0 != name;
                self.joints.push(JointInfo {
                    name,
                    kind: k,
                    limits,
                    coupling,
                    mimic,
                });
            }
            let lims = actuator_limits(&self.name, &self.joints, na)
                .map_err(|e| perr(&p, e.to_string()))?;
            self.actuators = act_kinds
                .into_iter()
                .zip(lims)
                .map(|((name, kind), limits)| ActuatorInfo {
                    name,
                    kind,
                    limits,
                    effort: None,
                })
                .collect();
            for i in 0..nr {
                let mut r = abi::ReferencePoint {
                    name: std::ptr::null(),
                    link: std::ptr::null(),
                    offset: [0.0; 3],
                };
                if (v.reference_point)(h, i, &mut r) != abi::OK {
                    return Err(perr(&p, format!("reference_point({i}) failed")));
                }
                self.reference_points.push(ReferencePoint {
                    name: c_string(&p, r.name, &format!("reference point {i}'s name"))?,
                    link: c_string(&p, r.link, &format!("reference point {i}'s link"))?,
                    offset: r.offset,
                });
            }
        }
        Ok(())
    }

    /// The library this hand came from.
    pub fn library_path(&self) -> &Path {
        &self.library_path
    }

    fn call_failed(&self, what: &str, code: i32) -> HandError {
        perr(
            &self.library_path,
            format!(
                "{what} failed with code {code}{}",
                if code == abi::ERR_PANIC {
                    " (the plugin panicked)"
                } else {
                    ""
                }
            ),
        )
    }
}

impl HandKinematics for DynamicHand {
    fn name(&self) -> &str {
        &self.name
    }
    fn joints(&self) -> &[JointInfo] {
        &self.joints
    }
    fn actuators(&self) -> &[ActuatorInfo] {
        &self.actuators
    }
    fn reference_points(&self) -> &[ReferencePoint] {
        &self.reference_points
    }
    fn reference_positions(&self, q_a: &[f64], out: &mut [Point3<f64>]) -> Result<(), HandError> {
        check_positions_args(self, q_a, out.len())?;
        // SAFETY: Point3<f64> is #[repr(C)] over [f64; 3], so `out` is 3·len contiguous doubles.
        let code = unsafe {
            (self.vtable.reference_positions)(
                self.handle,
                q_a.as_ptr(),
                q_a.len(),
                out.as_mut_ptr() as *mut f64,
                3 * out.len(),
            )
        };
        if code != abi::OK {
            return Err(self.call_failed("reference_positions", code));
        }
        if out.iter().any(|p| !p.coords.iter().all(|v| v.is_finite())) {
            return Err(perr(
                &self.library_path,
                "reference_positions returned a non-finite value",
            ));
        }
        Ok(())
    }
    fn reference_jacobian(&self, q_a: &[f64], out: faer::MatMut<'_, f64>) -> Result<(), HandError> {
        check_jacobian_args(self, q_a, out.nrows(), out.ncols())?;
        let (rows, cols, rs, cs) = (out.nrows(), out.ncols(), out.row_stride(), out.col_stride());
        // SAFETY: the strides and sizes are those of `out`, which we hold mutably.
        let code = unsafe {
            (self.vtable.reference_jacobian)(
                self.handle,
                q_a.as_ptr(),
                q_a.len(),
                out.as_ptr_mut(),
                rows,
                cols,
                rs,
                cs,
            )
        };
        if code != abi::OK {
            return Err(self.call_failed("reference_jacobian", code));
        }
        for c in 0..cols {
            for r in 0..rows {
                if !out[(r, c)].is_finite() {
                    return Err(perr(
                        &self.library_path,
                        "reference_jacobian returned a non-finite value",
                    ));
                }
            }
        }
        Ok(())
    }
}

/// Parameters of a `dynamic` hand section.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DynamicHandParams {
    /// The shared library, relative to the config file.
    pub library: String,
    /// Passed to the plugin's `create` as JSON.
    #[serde(default)]
    #[schemars(with = "serde_json::Map<String, serde_json::Value>")]
    pub config: toml::Table,
}

/// Registers `dynamic`.
pub struct DynamicHandsPlugin;

impl Plugin for DynamicHandsPlugin {
    fn build(&self, registry: &mut Registry) {
        registry.describe_params::<DynamicHandParams>(synhand_core::SectionKind::Source, "dynamic");
        registry.register_hand(
            "dynamic",
            "a hand from a shared library: `library = \"path\"` (C ABI v1, see hand-plugins/abi)",
            Box::new(|ctx: &HandContext<'_>| {
                let p: DynamicHandParams = ctx.section.params()?;
                let path = ctx.section.resolve_path(&p.library);
                let cfg = serde_json::to_value(&p.config)
                    .map_err(|e| ctx.section.error("config", e.to_string()))?;
                Ok(Arc::new(DynamicHand::load(&path, &cfg)?) as Arc<dyn HandKinematics>)
            }),
        );
    }
}
