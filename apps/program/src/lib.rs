//! # synhand-program
//!
//! Grasp programs written once, in the synergy space of whatever source is configured, and
//! played on any hand. A program never names a hand's joints.
//!
//! ```toml
//! name = "reach to grasp"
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
//! Two more kinds are part of the format: `parameters` (raw grasp parameters, for sources whose
//! input is grasp parameters, such as the muscle model) and `close-until-contact` (needs a contact
//! model). A method that cannot express a step is an error naming the step and the field.
//!
//! **Grasp libraries** map grasp names to synergy coordinates, per hand: each posture of a
//! posture table recorded on the source hand is encoded by the source (`z = encode(q)`) and
//! named by its `label` and `id` columns. So `cup` means the same posture under every method
//! with an inverse on that hand. `open` is the hand's zero posture (actuators at 0, clamped into
//! their limits), encoded.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use synhand_core::{InputKind, Pipeline, PostureSet, Registry, StepError};

/// How a step moves from where it starts to its target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
        duration: f64,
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
            | Step::CloseUntilContact { duration } => *duration,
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Program {
    #[serde(default)]
    pub name: String,
    #[serde(rename = "step")]
    pub steps: Vec<Step>,
}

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
        let text = std::fs::read_to_string(path).map_err(|e| ProgramError {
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
}

/// Hands on which each grasp name is known (from the registered datasets), for error messages.
pub fn grasp_hands(registry: &Registry) -> BTreeMap<String, Vec<String>> {
    let mut out: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for d in registry.datasets() {
        for n in dataset_names(d.csv) {
            let v = out.entry(n).or_default();
            let who = format!("`{}` (dataset {})", d.hand, d.name);
            if !v.contains(&who) {
                v.push(who);
            }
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
    let idx: Vec<usize> = ["id", "label"]
        .iter()
        .filter_map(|n| cols.iter().position(|c| c == n))
        .collect();
    let mut out = Vec::new();
    for l in lines {
        let f: Vec<&str> = l.split(',').map(|s| s.trim()).collect();
        for &i in &idx {
            if let Some(v) = f.get(i) {
                out.push(v.to_string());
            }
        }
    }
    out
}

impl GraspLibrary {
    /// Encodes every posture of every registered dataset recorded on the pipeline's source hand.
    /// Empty when the source has no inverse or no table exists for its hand.
    pub fn for_pipeline(pipe: &Pipeline, registry: &Registry) -> Self {
        let mut lib = GraspLibrary::default();
        let src = pipe.source();
        if src.input_kind() != InputKind::SynergyCoordinates {
            return lib;
        }
        let hand = pipe.source_hand();
        // `open`: the hand's zero posture (every actuator at 0, clamped into its limits; for the
        // hands shipped, fully extended), encoded.
        let mut q0 = vec![0.0; hand.n_actuators()];
        synhand_core::hand::clamp_to_limits(hand.actuators(), &mut q0);
        let mut z0 = vec![0.0; src.synergy_dim()];
        if src.encode(&q0, &mut z0).is_ok() {
            lib.grasps.insert("open".into(), z0);
        }
        for d in registry.datasets().filter(|d| d.hand == hand.name()) {
            let Ok(set) = PostureSet::parse(d.csv, Path::new(d.origin), d.unit, hand.as_ref())
            else {
                continue;
            };
            let labels = set.metadata("label").map(|l| l.to_vec());
            let mut ok = false;
            for n in 0..set.len() {
                let q: Vec<f64> = (0..set.postures.nrows())
                    .map(|r| set.postures[(r, n)])
                    .collect();
                let mut z = vec![0.0; src.synergy_dim()];
                if src.encode(&q, &mut z).is_err() {
                    break;
                }
                ok = true;
                lib.grasps.insert(set.labels[n].clone(), z.clone());
                if let Some(l) = &labels {
                    lib.grasps.insert(l[n].clone(), z);
                }
            }
            if ok {
                lib.sources.push(d.name.clone());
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
}

/// Turns a program into segments for `pipe`, starting from synergy coordinates `start`.
/// Fails, naming the step and the field, on anything the configured method cannot express.
pub fn compile(
    program: &Program,
    text: &str,
    file: &Path,
    pipe: &Pipeline,
    library: &GraspLibrary,
    registry: &Registry,
    start: &[f64],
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
    let nz = src.input_dim();
    let mut at = start.to_vec();
    let mut out = Vec::with_capacity(program.steps.len());
    let dt = pipe.dt();
    for (i, s) in program.steps.iter().enumerate() {
        let samples = (s.duration() / dt).round().max(1.0) as usize;
        let (to, interpolation, label) = match s {
            Step::Grasp { .. } | Step::Open { .. }
                if src.input_kind() != InputKind::SynergyCoordinates =>
            {
                return Err(err(i, if matches!(s, Step::Open { .. }) { "kind" } else { "grasp" }, format!("method `{method}` takes {:?} inputs, not synergy coordinates: it has no grasp library", src.input_kind())));
            }
            Step::Grasp {
                grasp,
                interpolation,
                ..
            } => match library.grasps.get(grasp) {
                Some(z) => (z.clone(), *interpolation, format!("grasp {grasp}")),
                None => {
                    let known: Vec<&String> = library.grasps.keys().collect();
                    let elsewhere = grasp_hands(registry)
                        .get(grasp)
                        .cloned()
                        .unwrap_or_default();
                    let hint = if elsewhere.is_empty() {
                        String::new()
                    } else {
                        format!(" `{grasp}` is defined on hand(s) {}: a method with an inverse there (e.g. pca) can express it.", elsewhere.join(", "))
                    };
                    return Err(err(
                        i,
                        "grasp",
                        format!("unknown grasp `{grasp}` for method `{method}` on hand `{hand}`; its library has {known:?}.{hint}"),
                    ));
                }
            },
            Step::Open { interpolation, .. } => match library.grasps.get("open") {
                Some(z) => (z.clone(), *interpolation, "open".to_string()),
                None => {
                    return Err(err(
                        i,
                        "kind",
                        format!("method `{method}` has no inverse, so it has no `open` grasp"),
                    ))
                }
            },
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
            Step::CloseUntilContact { .. } => {
                return Err(err(i, "kind", format!("`close-until-contact` needs a contact model, which method `{method}` with this pipeline does not have")));
            }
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
        });
        at = to;
    }
    Ok(out)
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

/// Plays compiled segments through the pipeline offline.
pub fn play(pipe: &mut Pipeline, segments: &[Segment]) -> Result<Playback, StepError> {
    pipe.reset();
    let mut cmd = vec![0.0; pipe.target_hand().n_actuators()];
    let mut pb = Playback {
        commands: vec![],
        source_postures: vec![],
        step_ends: vec![],
        target_errors: vec![],
        clamped_steps: 0,
    };
    let mut seg_now = 0;
    let end_step = |pb: &mut Playback, pipe: &Pipeline, seg: &Segment| {
        pb.step_ends.push(pb.commands.len() - 1);
        let err = pipe
            .synergy_coordinates()
            .iter()
            .zip(&seg.to)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        pb.target_errors.push(err);
    };
    for_each_input::<StepError>(segments, |i, u| {
        if i != seg_now {
            end_step(&mut pb, pipe, &segments[seg_now]);
            seg_now = i;
        }
        let r = pipe.step(u, &mut cmd)?;
        pb.clamped_steps += (r.clamped > 0) as usize;
        pb.commands.push(cmd.clone());
        pb.source_postures.push(pipe.source_posture().to_vec());
        Ok(())
    })?;
    if let Some(seg) = segments.get(seg_now) {
        if !pb.commands.is_empty() {
            end_step(&mut pb, pipe, seg);
        }
    }
    Ok(pb)
}
