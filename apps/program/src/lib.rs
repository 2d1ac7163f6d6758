//! # synhand-program
//!
//! Grasp programs written once, in the synergy space of whatever source is configured, and
//! played on any hand. A program never names a hand's joints.
//!
//! ```toml
//! name = "reach to grasp"
//! max_samples = 3600000        # optional: the most control steps the program may produce
//!
//! [[step]]
//! kind = "open"                  # to the library's `open` grasp
//! duration = 1.0                 # seconds
//! interpolation = "min-jerk"     # or "linear" (the default)
//!
//! [[step]]
//! kind = "grasp"                 # a named grasp of the grasp library
//! grasp = "cup"
//! duration = 1.5
//!
//! [[step]]
//! kind = "wait"
//! duration = 0.5
//!
//! [[step]]
//! kind = "synergy"               # explicit synergy coordinates
//! z = [0.2, -0.1]
//! duration = 1.0
//! ```
//!
//! Two more kinds: `parameters` (raw grasp parameters, for sources whose input is grasp
//! parameters, such as the muscle model) and `close-until-contact`:
//!
//! ```toml
//! [[step]]
//! kind = "close-until-contact"   # move towards a grasp; each finger stops at its first contact
//! grasp = "tripod"               # optional where the source has a `closure` input (the muscle
//! duration = 1.0                 # model: then the current inputs with closure 1)
//! ```
//!
//! The object is the config's `[object]` (in the target hand's base frame): a program stays
//! free of any hand's geometry. Contact is checked on the target hand, the one commanded; a
//! finger that touches keeps its actuators where they were for the rest of the program, while the
//! others go on ([`synhand_core::contact::ContactHold`]). Played with [`play_with_grasp`], the
//! grasp a closing ends with is judged by mechanics (`synhand-grasp`) and, where `[object]` has
//! a mass, squeezed so that it holds, or reported as one that cannot. A method that cannot
//! express a step is an error naming the step and the field.
//!
//! **Grasp libraries** map grasp names to a method's inputs. For a synergy-coordinate source,
//! per hand: each posture of a posture table recorded on the source hand is encoded by the
//! source (`z = encode(q)`) and named by its `label` and `id` columns, so `cup` means the same
//! posture under every method with an inverse on that hand; `open` is the hand's declared open
//! posture ([`synhand_core::HandKinematics::open_posture`]), encoded within its limits where the
//! method can. For a grasp-parameter source, the grasps
//! the method names itself ([`synhand_core::registry::NamedGrasps`]: the muscle model's 33 Feix
//! grasps). A table's `objects` column names, per posture, the objects it is the grasp for
//! (`cup;mug`): the paradigmatic hand's Feix table gives `cup`, `tennis_ball`, ... the taxonomy
//! grasps of those objects, so one program plays under PCA on the Xu hand and under Santello on
//! the paradigmatic hand. Names compare in [`grasp_key`] form, so `Large Diameter` and `large_diameter` are one;
//! an unknown name is an error that lists the hands and methods that do know it.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use synhand_core::contact::{ContactHold, Object};
pub use synhand_core::registry::grasp_key;
use synhand_core::{InputKind, Pipeline, PostureSet, Registry, StepError, SynergySource};

/// How a step moves from where it starts to its target.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "kebab-case")]
pub enum Interpolation {
    #[default]
    Linear,
    /// `s ↦ 10s³ − 15s⁴ + 6s⁵`, zero velocity and acceleration at both ends.
    MinJerk,
}

impl Interpolation {
    pub fn blend(self, s: f64) -> f64 {
        let s = s.clamp(0.0, 1.0);
        match self {
            Interpolation::Linear => s,
            Interpolation::MinJerk => s * s * s * (10.0 - 15.0 * s + 6.0 * s * s),
        }
    }
}

/// One step of a program.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Step {
    Grasp {
        grasp: String,
        duration: f64,
        #[serde(default)]
        interpolation: Interpolation,
    },
    Synergy {
        z: Vec<f64>,
        duration: f64,
        #[serde(default)]
        interpolation: Interpolation,
    },
    Parameters {
        values: Vec<f64>,
        duration: f64,
        #[serde(default)]
        interpolation: Interpolation,
    },
    Wait {
        duration: f64,
    },
    Open {
        duration: f64,
        #[serde(default)]
        interpolation: Interpolation,
    },
    CloseUntilContact {
        #[serde(default)]
        grasp: Option<String>,
        duration: f64,
        #[serde(default)]
        interpolation: Interpolation,
    },
}

impl Step {
    pub fn duration(&self) -> f64 {
        match self {
            Step::Grasp { duration, .. }
            | Step::Synergy { duration, .. }
            | Step::Parameters { duration, .. }
            | Step::Wait { duration }
            | Step::Open { duration, .. }
            | Step::CloseUntilContact { duration, .. } => *duration,
        }
    }
    pub fn kind(&self) -> &'static str {
        match self {
            Step::Grasp { .. } => "grasp",
            Step::Synergy { .. } => "synergy",
            Step::Parameters { .. } => "parameters",
            Step::Wait { .. } => "wait",
            Step::Open { .. } => "open",
            Step::CloseUntilContact { .. } => "close-until-contact",
        }
    }
}

/// A program file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Program {
    #[serde(default)]
    pub name: String,
    /// The most samples (control steps) the whole program may produce at the pipeline's rate:
    /// [`DEFAULT_MAX_SAMPLES`] unless the file says otherwise. A program longer than that is
    /// refused when compiled, naming the step that crosses the bound, instead of allocating
    /// until memory runs out (`duration = 1e300`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_samples: Option<usize>,
    #[serde(rename = "step")]
    pub steps: Vec<Step>,
}

/// The default bound on a program's samples: one hour at 1 kHz (3.6 · 10^6 samples; a playback
/// of that length holds a few hundred MB of commands).
pub const DEFAULT_MAX_SAMPLES: usize = 3_600_000;

/// An error in a program, naming the file, the step (1-based), its line and the field.
#[derive(Debug, Clone, PartialEq)]
pub struct ProgramError {
    pub file: PathBuf,
    pub line: Option<usize>,
    /// 1-based step number.
    pub step: Option<usize>,
    pub field: Option<String>,
    pub message: String,
}

impl std::fmt::Display for ProgramError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        write!(f, ": ")?;
        if let Some(s) = self.step {
            write!(f, "step {s}: ")?;
        }
        if let Some(x) = &self.field {
            write!(f, "field `{x}`: ")?;
        }
        write!(f, "{}", self.message)
    }
}

impl std::error::Error for ProgramError {}

/// The 1-based line of the `n`-th (0-based) `[[step]]` header.
fn step_line(text: &str, n: usize) -> Option<usize> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| l.trim() == "[[step]]")
        .nth(n)
        .map(|(i, _)| i + 1)
}

/// Which step a byte offset falls in.
fn step_at(text: &str, offset: usize) -> Option<usize> {
    let mut n = 0;
    let mut start = 0;
    for line in text.split_inclusive('\n') {
        if start > offset {
            break;
        }
        if line.trim() == "[[step]]" {
            n += 1;
        }
        start += line.len();
    }
    (n > 0).then_some(n)
}

impl Program {
    /// Parses a program; errors carry the step and line.
    pub fn parse(text: &str, file: &Path) -> Result<Self, ProgramError> {
        let p: Program = toml::from_str(text).map_err(|e| {
            let (line, step) = match e.span() {
                Some(s) => (
                    Some(text[..s.start.min(text.len())].matches('\n').count() + 1),
                    step_at(text, s.start),
                ),
                None => (None, None),
            };
            let msg = e.message().to_string();
            let field = ["unknown field `", "missing field `", "unknown variant `"]
                .iter()
                .find_map(|p| msg.strip_prefix(p).and_then(|s| s.split('`').next()))
                .map(|s| {
                    if msg.starts_with("unknown variant") {
                        "kind".to_string()
                    } else {
                        s.to_string()
                    }
                });
            ProgramError {
                file: file.into(),
                line,
                step,
                field,
                message: msg,
            }
        })?;
        if p.steps.is_empty() {
            return Err(ProgramError {
                file: file.into(),
                line: None,
                step: None,
                field: Some("step".into()),
                message: "a program needs at least one [[step]]".into(),
            });
        }
        for (i, s) in p.steps.iter().enumerate() {
            let d = s.duration();
            if !(d.is_finite() && d >= 0.0) {
                return Err(ProgramError {
                    file: file.into(),
                    line: step_line(text, i),
                    step: Some(i + 1),
                    field: Some("duration".into()),
                    message: format!("expected a duration in seconds >= 0, found {d}"),
                });
            }
        }
        Ok(p)
    }

    /// Reads a program file.
    pub fn load(path: &Path) -> Result<(Self, String), ProgramError> {
        let text = synhand_core::output::read_input(path).map_err(|e| ProgramError {
            file: path.into(),
            line: None,
            step: None,
            field: None,
            message: format!("cannot read: {e}"),
        })?;
        Ok((Self::parse(&text, path)?, text))
    }
}

/// Grasp names → synergy coordinates for one source, with where each came from.
#[derive(Debug, Clone, Default)]
pub struct GraspLibrary {
    pub grasps: BTreeMap<String, Vec<f64>>,
    /// Datasets the grasps were encoded from.
    pub sources: Vec<String>,
    /// The source-hand posture (radians) each encoded grasp was encoded from, by the same
    /// key: what its inputs should reproduce (`synhand grasps` reports how closely they do).
    /// Empty for grasps a method defines by its own inputs.
    pub definitions: BTreeMap<String, Vec<f64>>,
}

/// Where each grasp name is known (keys in [`grasp_key`] form), for error messages: the hands
/// of the registered posture tables, and the methods that name grasps themselves.
pub fn grasp_sources(registry: &Registry) -> BTreeMap<String, Vec<String>> {
    let mut out: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let mut add = |name: &str, who: String| {
        let v = out.entry(grasp_key(name)).or_default();
        if !v.contains(&who) {
            v.push(who);
        }
    };
    for d in registry.datasets() {
        for n in dataset_names(d.csv) {
            add(
                &n,
                format!(
                    "hand `{}` (dataset {}, under a method with an inverse such as pca)",
                    d.hand, d.name
                ),
            );
        }
    }
    for g in registry.all_named_grasps() {
        for (n, _) in &g.grasps {
            add(n, format!("method `{}` ({})", g.method, g.origin));
        }
    }
    out
}

/// The `id` and `label` values of a posture table.
fn dataset_names(csv: &str) -> Vec<String> {
    let mut lines = csv
        .lines()
        .filter(|l| !l.trim_start().starts_with('#') && !l.trim().is_empty());
    let Some(header) = lines.next() else {
        return vec![];
    };
    let cols: Vec<&str> = header.split(',').map(|s| s.trim()).collect();
    let idx: Vec<usize> = ["id", "label", "objects"]
        .iter()
        .filter_map(|n| cols.iter().position(|c| c == n))
        .collect();
    let mut out = Vec::new();
    for l in lines {
        let f: Vec<&str> = l.split(',').map(|s| s.trim()).collect();
        for &i in &idx {
            if let Some(v) = f.get(i) {
                out.extend(v.split(';').filter(|s| !s.is_empty()).map(String::from));
            }
        }
    }
    out
}

impl GraspLibrary {
    /// Encodes every posture of `set`, each first turned into a source-hand posture by `to_source`
    /// (the identity for the source hand's own tables), under its label and its `label` and
    /// `objects` names. `false` when the source encodes none.
    fn add_set(
        &mut self,
        set: &PostureSet,
        src: &dyn SynergySource,
        to_source: impl Fn(&[f64]) -> Option<Vec<f64>>,
    ) -> bool {
        let labels = set.metadata("label").map(|l| l.to_vec());
        // An `objects` column names objects this grasp is the grasp for (`cup;mug`), so a
        // program naming an object plays on hands whose table knows only grasp types.
        let objects = set.metadata("objects").map(|l| l.to_vec());
        let mut ok = false;
        for n in 0..set.len() {
            let q: Vec<f64> = (0..set.postures.nrows())
                .map(|r| set.postures[(r, n)])
                .collect();
            let Some(q) = to_source(&q) else { continue };
            let mut z = vec![0.0; src.synergy_dim()];
            if src.encode(&q, &mut z).is_err() {
                break;
            }
            ok = true;
            let mut names = vec![set.labels[n].clone()];
            if let Some(l) = &labels {
                names.push(l[n].clone());
            }
            if let Some(o) = &objects {
                names.extend(
                    o[n].split(';')
                        .filter(|s| !s.trim().is_empty())
                        .map(String::from),
                );
            }
            for name in names {
                self.grasps.insert(grasp_key(&name), z.clone());
                self.definitions.insert(grasp_key(&name), q.clone());
            }
        }
        ok
    }

    /// The inputs of a grasp, by name in any [`grasp_key`] spelling.
    pub fn get(&self, name: &str) -> Option<&Vec<f64>> {
        self.grasps.get(&grasp_key(name))
    }

    /// Encodes every posture of every registered dataset recorded on the pipeline's source hand.
    /// Empty when the source has no inverse or no table exists for its hand.
    pub fn for_pipeline(pipe: &Pipeline, registry: &Registry) -> Self {
        let mut lib = GraspLibrary::default();
        let src = pipe.source();
        if src.input_kind() == InputKind::GraspParameters {
            if let Some(g) = registry.named_grasps(src.method()) {
                for (n, p) in &g.grasps {
                    if p.len() == src.input_dim() {
                        lib.grasps.insert(grasp_key(n), p.clone());
                    }
                }
                lib.sources.push(g.origin.clone());
            }
            return lib;
        }
        if src.input_kind() != InputKind::SynergyCoordinates {
            return lib;
        }
        let hand = pipe.source_hand();
        // `open`: the hand's declared open posture (HandKinematics::open_posture), encoded
        // within the hand's limits where the method can (Xu et al., Eq. 19), else by its
        // inverse: the synergy coordinates nearest to it.
        let q0 = hand.open_posture();
        let limits: Vec<[f64; 2]> = hand.actuators().iter().map(|a| a.limits).collect();
        let mut z0 = vec![0.0; src.synergy_dim()];
        if src.encode_within_limits(&q0, &limits, &mut z0).is_ok()
            || src.encode(&q0, &mut z0).is_ok()
        {
            lib.grasps.insert("open".into(), z0);
            lib.definitions.insert("open".into(), q0.clone());
        }
        let own: Vec<&synhand_core::Dataset> = registry
            .datasets()
            .filter(|d| d.hand == hand.name())
            .collect();
        for d in &own {
            let Ok(set) = PostureSet::parse(d.csv, Path::new(d.origin), d.unit, hand.as_ref())
            else {
                continue;
            };
            if lib.add_set(&set, src, |q| Some(q.to_vec())) {
                lib.sources.push(d.name.clone());
            }
        }
        if own.is_empty() {
            // A hand with no table of its own takes the tables meant for every human-like
            // hand, carried by joint role from the hand they were written on.
            for d in registry.datasets() {
                let Some(from) = d.carry_from else { continue };
                let Ok(from_hand) = registry.build_hand(&synhand_core::Section::named(
                    synhand_core::SectionKind::Source,
                    from,
                )) else {
                    continue;
                };
                let Ok(pairs) =
                    synhand_core::roles::correspondence(from_hand.as_ref(), hand.as_ref())
                else {
                    continue;
                };
                let Ok(set) =
                    PostureSet::parse(d.csv, Path::new(d.origin), d.unit, from_hand.as_ref())
                else {
                    continue;
                };
                let limits: Vec<[f64; 2]> = hand.actuators().iter().map(|a| a.limits).collect();
                let carry = |q: &[f64]| {
                    let mut out = hand.open_posture();
                    for p in &pairs {
                        let v = p.scale * p.source_coupling.apply(q[p.source_coupling.actuator])
                            + p.offset;
                        let [lo, hi] = limits[p.target_actuator];
                        out[p.target_actuator] = v.clamp(lo, hi);
                    }
                    out.iter().all(|v| v.is_finite()).then_some(out)
                };
                if lib.add_set(&set, src, carry) {
                    lib.sources
                        .push(format!("{} (carried by joint role from `{from}`)", d.name));
                }
            }
        }
        lib
    }
}

/// One compiled step: move from `from` to `to` in synergy space over `samples` control steps.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    pub step: usize,
    pub kind: &'static str,
    pub label: String,
    pub from: Vec<f64>,
    pub to: Vec<f64>,
    pub samples: usize,
    pub interpolation: Interpolation,
    /// A `close-until-contact` step: fingers stop at their first contact with the object.
    pub until_contact: bool,
}

/// Turns a program into segments for `pipe`, starting from the source's inputs `start`.
/// `object` is the config's `[object]`, which `close-until-contact` steps need. Fails, naming the
/// step and the field, on anything the configured method cannot express.
#[allow(clippy::too_many_arguments)]
pub fn compile(
    program: &Program,
    text: &str,
    file: &Path,
    pipe: &Pipeline,
    library: &GraspLibrary,
    registry: &Registry,
    start: &[f64],
    object: Option<&Object>,
) -> Result<Vec<Segment>, ProgramError> {
    let src = pipe.source();
    let method = src.method().to_string();
    let hand = pipe.source_hand().name().to_string();
    let err = |i: usize, field: &str, message: String| ProgramError {
        file: file.into(),
        line: step_line(text, i),
        step: Some(i + 1),
        field: Some(field.into()),
        message,
    };
    let lookup = |i: usize, field: &str, grasp: &str| -> Result<Vec<f64>, ProgramError> {
        if let Some(z) = library.get(grasp) {
            return Ok(z.clone());
        }
        let elsewhere = grasp_sources(registry)
            .get(&grasp_key(grasp))
            .cloned()
            .unwrap_or_default();
        let hint = if elsewhere.is_empty() {
            " No registered hand or method knows it.".to_string()
        } else {
            format!(" `{grasp}` is known to {}.", elsewhere.join("; "))
        };
        let have = if library.grasps.is_empty() {
            format!(
                "it has no grasp library ({:?} inputs{})",
                src.input_kind(),
                if src.input_kind() == InputKind::SynergyCoordinates {
                    ", no inverse or no posture table on this hand"
                } else {
                    ", and it names no grasps"
                }
            )
        } else {
            format!(
                "its library has {:?}",
                library.grasps.keys().collect::<Vec<_>>()
            )
        };
        Err(err(
            i,
            field,
            format!(
                "unknown grasp `{grasp}` for method `{method}` on hand `{hand}`: {have}.{hint}"
            ),
        ))
    };
    let nz = src.input_dim();
    let mut at = start.to_vec();
    let mut out = Vec::with_capacity(program.steps.len());
    let dt = pipe.dt();
    let max_samples = program.max_samples.unwrap_or(DEFAULT_MAX_SAMPLES);
    let mut total = 0.0f64;
    for (i, s) in program.steps.iter().enumerate() {
        let samples_f = (s.duration() / dt).round().max(1.0);
        total += samples_f;
        if total > max_samples as f64 {
            return Err(err(
                i,
                "duration",
                format!(
                    "the program reaches {} samples by this step ({} s at {} Hz), more than its \
                     bound of {max_samples}: shorten it, or raise `max_samples` at the top of \
                     the program",
                    synhand_core::runtime::number(total),
                    synhand_core::runtime::number(s.duration()),
                    synhand_core::runtime::number(1.0 / dt)
                ),
            ));
        }
        let samples = samples_f as usize;
        let (to, interpolation, label) = match s {
            Step::Grasp {
                grasp,
                interpolation,
                ..
            } => (
                lookup(i, "grasp", grasp)?,
                *interpolation,
                format!("grasp {grasp}"),
            ),
            Step::Open { interpolation, .. } => (
                lookup(i, "kind", "open")?,
                *interpolation,
                "open".to_string(),
            ),
            Step::CloseUntilContact {
                grasp,
                interpolation,
                ..
            } => {
                if object.is_none() {
                    return Err(err(i, "kind", "`close-until-contact` needs an object to close on: add an [object] section to the config (shape, size, and pose in the target hand's base frame)".into()));
                }
                match grasp {
                    Some(g) => (
                        lookup(i, "grasp", g)?,
                        *interpolation,
                        format!("close on {g}"),
                    ),
                    None => {
                        let Some(k) = src.input_names().iter().position(|n| n == "closure") else {
                            return Err(err(i, "grasp", format!("method `{method}` has no `closure` input: name the grasp to close towards (`grasp = \"...\"`)")));
                        };
                        let mut to = at.clone();
                        to[k] = src.input_range(k).1;
                        (to, *interpolation, "close".to_string())
                    }
                }
            }
            Step::Synergy {
                z, interpolation, ..
            } => {
                if src.input_kind() != InputKind::SynergyCoordinates {
                    return Err(err(
                        i,
                        "z",
                        format!(
                            "method `{method}` takes {:?} inputs, not synergy coordinates",
                            src.input_kind()
                        ),
                    ));
                }
                if z.len() != nz {
                    return Err(err(i, "z", format!("expected {nz} synergy coordinates ({:?}) for method `{method}`, found {}", src.input_names(), z.len())));
                }
                if z.iter().any(|v| !v.is_finite()) {
                    return Err(err(i, "z", "values must be finite".into()));
                }
                (z.clone(), *interpolation, format!("z = {z:?}"))
            }
            Step::Parameters {
                values,
                interpolation,
                ..
            } => {
                if src.input_kind() != InputKind::GraspParameters {
                    return Err(err(i, "kind", format!("method `{method}` cannot express raw grasp parameters (its inputs are {:?}); a grasp-parameter source such as the muscle model can", src.input_kind())));
                }
                if values.len() != nz {
                    return Err(err(
                        i,
                        "values",
                        format!("expected {nz} values, found {}", values.len()),
                    ));
                }
                (
                    values.clone(),
                    *interpolation,
                    format!("parameters {values:?}"),
                )
            }
            Step::Wait { .. } => (at.clone(), Interpolation::Linear, "wait".into()),
        };
        for (k, v) in to.iter().enumerate() {
            let (lo, hi) = src.input_range(k);
            if *v < lo || *v > hi {
                return Err(err(
                    i,
                    "z",
                    format!("input {k} = {v} is outside [{lo}, {hi}]"),
                ));
            }
        }
        out.push(Segment {
            step: i + 1,
            kind: s.kind(),
            label,
            from: at.clone(),
            to: to.clone(),
            samples,
            interpolation,
            until_contact: matches!(s, Step::CloseUntilContact { .. }),
        });
        at = to;
    }
    Ok(out)
}

/// Loads a grasp program file and compiles it for `pipe` (built from `cfg` with `registry`), from the
/// source's zero input: the program and its segments. Errors name the program file.
pub fn load_and_compile(
    program: &std::path::Path,
    cfg: &synhand_core::Config,
    pipe: &Pipeline,
    registry: &Registry,
) -> Result<(Program, Vec<Segment>), synhand_core::Error> {
    let here = |e: &dyn std::fmt::Display| {
        synhand_core::Error::io(
            program,
            e.to_string()
                .trim_start_matches(&format!("{}: ", program.display()))
                .to_string(),
        )
    };
    let (prog, text) = crate::Program::load(program).map_err(|e| here(&e))?;
    let lib = crate::GraspLibrary::for_pipeline(pipe, registry);
    let start = vec![0.0; pipe.source().input_dim()];
    let segs = crate::compile(
        &prog,
        &text,
        program,
        pipe,
        &lib,
        registry,
        &start,
        cfg.object.as_ref(),
    )
    .map_err(|e| here(&e))?;
    Ok((prog, segs))
}

/// What playing a program produced.
#[derive(Debug, Clone)]
pub struct Playback {
    /// One command per control step.
    pub commands: Vec<Vec<f64>>,
    /// Source-hand postures, one per control step.
    pub source_postures: Vec<Vec<f64>>,
    /// The index into `commands` of each step's last sample.
    pub step_ends: Vec<usize>,
    /// How far each step ended from its synergy target (max |z − target|).
    pub target_errors: Vec<f64>,
    pub clamped_steps: usize,
    /// What each `close-until-contact` step touched.
    pub contacts: Vec<StepContacts>,
}

/// The fingers of the target hand that a `close-until-contact` step stopped on the object.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepContacts {
    /// The grasp's quality and squeeze at the step's end, where grasp analysis ran
    /// ([`play_with_grasp`]); `Err` says why it could not.
    pub grasp: Option<Result<synhand_grasp::Summary, String>>,
    /// 1-based step number.
    pub step: usize,
    /// Reference points (fingertips) of the fingers in contact at the step's end.
    pub touched: Vec<String>,
    /// Per reference point: the sample at which its finger stopped, counted from the start of
    /// the hold (the first of consecutive `close-until-contact` steps; 0: already in contact).
    pub stopped_at: Vec<Option<usize>>,
    /// Per finger: the pieces of its chain that touched.
    pub contact_pieces: Vec<Vec<usize>>,
    /// The contact posture the hold reached, before any squeeze (target actuators).
    pub contact_posture: Vec<f64>,
}

/// Calls `f` with each control step's input, in order: the segments sampled at the pipeline's
/// rate with their interpolations. Offline playback and online playback (`synhand play --online`,
/// which publishes these inputs to a running node) both go through here.
pub fn for_each_input<E>(
    segments: &[Segment],
    mut f: impl FnMut(usize, &[f64]) -> Result<(), E>,
) -> Result<(), E> {
    let n = segments.first().map(|s| s.from.len()).unwrap_or(0);
    let mut u = vec![0.0; n];
    for (i, seg) in segments.iter().enumerate() {
        for k in 1..=seg.samples {
            let a = seg.interpolation.blend(k as f64 / seg.samples as f64);
            for (j, v) in u.iter_mut().enumerate() {
                *v = seg.from[j] + a * (seg.to[j] - seg.from[j]);
            }
            f(i, &u)?;
        }
    }
    Ok(())
}

/// Plays compiled segments through the pipeline offline. `close-until-contact` segments stop
/// each finger of the target hand at its first contact with `object`
/// ([`ContactHold`], capsule radii from the hand's collision geometry, else
/// [`DEFAULT_FINGER_RADIUS`](synhand_core::contact::DEFAULT_FINGER_RADIUS)); the fingers stay
/// held through the `wait` and `close-until-contact` steps that follow, and the next other step
/// releases them smoothly: its commands start at the held ones and blend into its own by its
/// interpolation, clamped to the limits.
pub fn play(
    pipe: &mut Pipeline,
    segments: &[Segment],
    object: Option<&Object>,
) -> Result<Playback, StepError> {
    play_with_grasp(pipe, segments, object, None)
}

/// How `close-until-contact` steps judge and squeeze their grasps.
#[derive(Debug, Clone, PartialEq)]
pub struct Grasping {
    pub settings: synhand_core::grasp::GraspSettings,
    pub properties: synhand_core::grasp::ObjectProperties,
}

impl Grasping {
    /// From a config's `[grasp]` and `[object]`.
    pub fn of(config: &synhand_core::Config) -> Self {
        Self {
            settings: config.grasp.clone(),
            properties: config.object_properties,
        }
    }

    /// Whether steps squeeze: `[grasp] squeeze`, by default when the object has a mass.
    pub fn squeezes(&self) -> bool {
        self.settings
            .squeeze
            .unwrap_or(self.properties.mass.is_some())
    }
}

/// As [`play`], and with `grasping`, every `close-until-contact` step (the last of consecutive
/// ones) is analysed at its end ([`synhand_grasp::analyze_on_pipeline`]: force closure, ε,
/// σ_min(G)) and, where [`Grasping::squeezes`], squeezed: the least-effort squeeze
/// ([`synhand_grasp::squeeze`]) is added to the held actuators over
/// `[grasp] squeeze_duration` more samples (min-jerk, clamped to the limits), and the hold keeps
/// it. A grasp that cannot hold is not squeezed; its report says why.
pub fn play_with_grasp(
    pipe: &mut Pipeline,
    segments: &[Segment],
    object: Option<&Object>,
    grasping: Option<&Grasping>,
) -> Result<Playback, StepError> {
    pipe.reset();
    let target = pipe.target_hand().clone();
    let limits = target.actuators().to_vec();
    let mut cmd = vec![0.0; target.n_actuators()];
    let mut pb = Playback {
        commands: vec![],
        source_postures: vec![],
        step_ends: vec![],
        target_errors: vec![],
        clamped_steps: 0,
        contacts: vec![],
    };
    let mut hold: Option<ContactHold<'_>> = None;
    let mut pending_grasp: Option<Result<synhand_grasp::Summary, String>> = None;
    let mut contact_posture: Option<Vec<f64>> = None;
    // The release of a hold: the held command, then (from the step's first sample) its offset.
    let mut release: Option<(Vec<f64>, Option<Vec<f64>>)> = None;
    let (mut seg_now, mut k) = (usize::MAX, 0usize);
    let end_step = |pb: &mut Playback,
                    pipe: &Pipeline,
                    seg: &Segment,
                    hold: &Option<ContactHold<'_>>,
                    grasp: Option<Result<synhand_grasp::Summary, String>>,
                    contact_posture: Option<Vec<f64>>| {
        pb.step_ends.push(pb.commands.len() - 1);
        let err = pipe
            .synergy_coordinates()
            .iter()
            .zip(&seg.to)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        pb.target_errors.push(err);
        if let (true, Some(h)) = (seg.until_contact, hold) {
            pb.contacts.push(StepContacts {
                grasp,
                step: seg.step,
                touched: target
                    .reference_points()
                    .iter()
                    .zip(h.stopped_at())
                    .filter(|(_, s)| s.is_some())
                    .map(|(r, _)| r.name.clone())
                    .collect(),
                stopped_at: h.stopped_at().to_vec(),
                contact_pieces: h.contact_pieces().to_vec(),
                contact_posture: contact_posture
                    .clone()
                    .unwrap_or_else(|| h.posture().to_vec()),
            });
        }
    };
    for_each_input::<StepError>(segments, |i, u| {
        if i != seg_now {
            if seg_now != usize::MAX {
                end_step(
                    &mut pb,
                    pipe,
                    &segments[seg_now],
                    &hold,
                    pending_grasp.take(),
                    contact_posture.take(),
                );
            }
            seg_now = i;
            k = 0;
        }
        k += 1;
        let seg = &segments[i];
        let r = pipe.step(u, &mut cmd)?;
        if k == 1 {
            // A new step: start, keep or release a hold.
            if seg.until_contact {
                if hold.is_none() {
                    let start = pb.commands.last().unwrap_or(&cmd).clone();
                    let o = object.ok_or_else(|| {
                        StepError::Hand(synhand_core::HandError::Invalid {
                            hand: target.name().to_string(),
                            message: format!(
                                "step {}: `close-until-contact` needs an object",
                                seg.step
                            ),
                        })
                    })?;
                    hold = Some(ContactHold::new(
                        target.as_ref(),
                        o,
                        synhand_core::contact::DEFAULT_FINGER_RADIUS,
                        &start,
                    )?);
                }
            } else if seg.kind != "wait" {
                if let Some(h) = hold.take() {
                    release = Some((h.posture().to_vec(), None));
                }
            }
        }
        if let Some(h) = hold.as_mut() {
            h.apply(&mut cmd)?;
        } else if let Some((held, offset)) = release.as_mut() {
            if k == 1 {
                *offset = Some(held.iter().zip(&cmd).map(|(h, c)| h - c).collect());
            }
            let a = seg.interpolation.blend(k as f64 / seg.samples as f64);
            if let Some(off) = offset {
                for (c, o) in cmd.iter_mut().zip(off.iter()) {
                    *c += (1.0 - a) * o;
                }
            }
            synhand_core::hand::clamp_to_limits(&limits, &mut cmd);
            if k == seg.samples {
                release = None;
            }
        }
        pb.clamped_steps += (r.clamped > 0) as usize;
        pb.commands.push(cmd.clone());
        pb.source_postures.push(pipe.source_posture().to_vec());
        let last_of_closing = seg.until_contact
            && k == seg.samples
            && !segments.get(i + 1).is_some_and(|n| n.until_contact);
        if let (true, Some(g), Some(h), Some(o)) =
            (last_of_closing, grasping, hold.as_mut(), object)
        {
            contact_posture = Some(h.posture().to_vec());
            pending_grasp = Some(squeeze_step(pipe, &mut pb, h, o, g, &limits, seg));
        }
        Ok(())
    })?;
    if seg_now != usize::MAX && !pb.commands.is_empty() {
        end_step(
            &mut pb,
            pipe,
            &segments[seg_now],
            &hold,
            pending_grasp.take(),
            contact_posture.take(),
        );
    }
    Ok(pb)
}

/// Analyses the grasp a hold ends with and, where it squeezes and the grasp can hold, commands
/// the squeeze (see [`play_with_grasp`]).
fn squeeze_step(
    pipe: &mut Pipeline,
    pb: &mut Playback,
    hold: &mut ContactHold<'_>,
    object: &Object,
    g: &Grasping,
    limits: &[synhand_core::ActuatorInfo],
    seg: &Segment,
) -> Result<synhand_grasp::Summary, String> {
    let q = hold.posture().to_vec();
    let squeeze = g.squeezes();
    let options = synhand_grasp::Options {
        squeeze,
        ..Default::default()
    };
    let (a, space) = synhand_grasp::analyze_on_pipeline(
        pipe,
        &q,
        object,
        hold.contact_pieces(),
        &g.settings,
        &g.properties,
        &options,
    )
    .map_err(|e| format!("step {}: {e}", seg.step))?;
    let mut summary = synhand_grasp::Summary::of(&a, space);
    let Some(s) = a.squeeze.as_ref().filter(|s| s.holds) else {
        return Ok(summary);
    };
    // Only held actuators take the squeeze (the others follow the stream).
    let dq: Vec<f64> = s
        .dq_r
        .iter()
        .enumerate()
        .map(|(k, d)| if hold.is_held(k) { *d } else { 0.0 })
        .collect();
    let mut target = q.clone();
    for (t, d) in target.iter_mut().zip(&dq) {
        *t += d;
    }
    let clamped = synhand_core::hand::clamp_to_limits(limits, &mut target);
    let applied: Vec<f64> = target.iter().zip(&q).map(|(t, q)| t - q).collect();
    let n = (g.settings.squeeze_duration / pipe.dt()).round().max(1.0) as usize;
    let source = pipe.source_posture().to_vec();
    for j in 1..=n {
        let a = Interpolation::MinJerk.blend(j as f64 / n as f64);
        let c: Vec<f64> = q.iter().zip(&applied).map(|(q, d)| q + a * d).collect();
        pb.commands.push(c);
        pb.source_postures.push(source.clone());
    }
    hold.offset_held(&applied);
    if let Some(sq) = summary.squeeze.as_mut() {
        sq.clamped = clamped;
    }
    Ok(summary)
}
