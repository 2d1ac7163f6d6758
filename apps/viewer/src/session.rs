//! One viewer session: a config's pipeline, stepped by the page.

use crate::geometry;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use synhand_core::{Config, Error, HandKinematics, Pipeline, Registry, StepReport};
use synhand_program::{GraspLibrary, Playback, Segment};

/// A slider move is stepped as a ramp: no input component changes by more than `1/RAMP_STEPS` of
/// its slider's range in one step, so a velocity-level mapping (the virtual sphere) sees the
/// motion a real input device would give it rather than one jump. Every stepped input is kept
/// ([`Session::inputs_csv`]).
pub const RAMP_STEPS: usize = 50;

/// What `synhand view` adds to the config.
#[derive(Debug, Clone, Default)]
pub struct SessionOptions {
    /// A grasp program to play back on the page's timeline.
    pub program: Option<PathBuf>,
    /// Follow the config's running node (`synhand run`): its posture and command services.
    pub live: bool,
}

/// The newest posture and command a running node published, kept by the live thread.
#[derive(Debug, Clone, Default)]
struct LiveSample {
    posture: Option<(u64, Vec<f64>)>,
    command: Option<(u64, u64, Vec<f64>)>,
    mode: Option<&'static str>,
    error: Option<String>,
}

/// Subscribes to the node's services on its own thread (iceoryx2 ports stay on the thread that
/// made them) and keeps the newest samples.
fn follow(config: &Config) -> Arc<Mutex<LiveSample>> {
    let out = Arc::new(Mutex::new(LiveSample::default()));
    let (config, shared) = (config.clone(), out.clone());
    std::thread::spawn(move || {
        let mut m = match synhand_runtime::client::Monitor::for_config(&config) {
            Ok(m) => m,
            Err(e) => {
                shared.lock().unwrap_or_else(|p| p.into_inner()).error = Some(e.to_string());
                return;
            }
        };
        loop {
            let _ = m.connect();
            m.poll();
            {
                let mut s = shared.lock().unwrap_or_else(|p| p.into_inner());
                if let Some(p) = m.posture() {
                    s.posture = Some((p.input_seq, p.values.get().unwrap_or(&[]).to_vec()));
                }
                if let Some(c) = m.command() {
                    s.command = Some((
                        c.header.seq,
                        c.input_seq,
                        c.values.get().unwrap_or(&[]).to_vec(),
                    ));
                }
                s.mode = m
                    .status()
                    .and_then(|st| synhand_core::wire::Mode::from_code(st.mode))
                    .map(|md| md.name());
            }
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
    });
    out
}

/// A grasp program compiled for the config and played offline once, for the timeline.
struct Program {
    name: String,
    segments: Vec<Segment>,
    playback: Playback,
}

/// The pipeline and what the page may ask of it. See the crate docs for the messages.
pub struct Session {
    config_path: PathBuf,
    config: Config,
    pipe: Pipeline,
    library: GraspLibrary,
    /// Per input component: the slider's `[lo, hi]` and whether the method bounds it there.
    ranges: Vec<([f64; 2], bool)>,
    input: Vec<f64>,
    command: Vec<f64>,
    report: StepReport,
    /// Every input stepped since the start (or the last reset), in order.
    log: Vec<Vec<f64>>,
    grasp: Option<String>,
    program: Option<Program>,
    live: Option<Arc<Mutex<LiveSample>>>,
}

fn slider_ranges(pipe: &Pipeline, library: &GraspLibrary) -> Vec<([f64; 2], bool)> {
    let src = pipe.source();
    (0..src.input_dim())
        .map(|i| {
            let (lo, hi) = src.input_range(i);
            if lo.is_finite() && hi.is_finite() {
                return ([lo, hi], true);
            }
            // Unbounded: the span of the grasp library and 0, widened by a tenth.
            let (mut a, mut b) = (0.0f64, 0.0f64);
            for g in library.grasps.values() {
                if let Some(v) = g.get(i) {
                    a = a.min(*v);
                    b = b.max(*v);
                }
            }
            let m = if b > a { 0.1 * (b - a) } else { 1.0 };
            ([(a - m).max(lo), (b + m).min(hi)], false)
        })
        .collect()
}

/// A mesh file's format as the page's loaders name it: its extension in lower case.
fn mesh_format(m: &synhand_core::LinkMesh) -> String {
    m.file
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

impl Session {
    /// Builds the config's pipeline (and, with a program, compiles and plays it), then steps it
    /// once at the source's `open` grasp where its library has one, else at the input nearest 0.
    pub fn new(
        config_path: &Path,
        registry: &Registry,
        opts: SessionOptions,
    ) -> Result<Self, Error> {
        let config = Config::load(config_path)?;
        let pipe = Pipeline::from_config(&config, registry)?;
        let library = GraspLibrary::for_pipeline(&pipe, registry);
        let ranges = slider_ranges(&pipe, &library);
        let program = match &opts.program {
            None => None,
            Some(path) => {
                let mut p = Pipeline::from_config(&config, registry)?;
                let (prog, segments) =
                    synhand_program::load_and_compile(path, &config, &p, registry)?;
                let grasping = synhand_program::Grasping::of(&config);
                let playback = synhand_program::play_with_grasp(
                    &mut p,
                    &segments,
                    config.object.as_ref(),
                    Some(&grasping),
                )?;
                Some(Program {
                    name: prog.name,
                    segments,
                    playback,
                })
            }
        };
        let n = pipe.target_hand().n_actuators();
        let mut s = Self {
            config_path: config_path.to_path_buf(),
            config,
            pipe,
            library,
            ranges,
            input: Vec::new(),
            command: vec![0.0; n],
            report: StepReport::default(),
            log: Vec::new(),
            grasp: None,
            program,
            live: None,
        };
        if opts.live {
            s.live = Some(follow(&s.config));
        }
        s.start()?;
        Ok(s)
    }

    /// The first step: `open`, or each input's value nearest 0 within its range.
    fn start(&mut self) -> Result<(), Error> {
        self.pipe.reset();
        self.log.clear();
        let first = match self.library.get("open") {
            Some(z) if z.len() == self.ranges.len() => {
                self.grasp = Some("open".into());
                z.clone()
            }
            _ => {
                self.grasp = None;
                self.ranges
                    .iter()
                    .map(|(r, _)| 0.0f64.clamp(r[0], r[1]))
                    .collect()
            }
        };
        let first = self.clamp_to_sliders(&first);
        self.step_once(&first).map_err(|e| {
            Error::io(
                &self.config_path,
                format!("the viewer's first step (input {first:?}) failed: {e}"),
            )
        })
    }

    fn clamp_to_sliders(&self, u: &[f64]) -> Vec<f64> {
        u.iter()
            .zip(&self.ranges)
            .map(|(v, (r, bounded))| if *bounded { v.clamp(r[0], r[1]) } else { *v })
            .collect()
    }

    fn step_once(&mut self, u: &[f64]) -> Result<(), synhand_core::StepError> {
        self.report = self.pipe.step(u, &mut self.command)?;
        self.input = u.to_vec();
        self.log.push(u.to_vec());
        Ok(())
    }

    /// Steps from the current input to `to` by the ramp ([`RAMP_STEPS`]).
    fn ramp_to(&mut self, to: &[f64]) -> Result<usize, String> {
        let from = self.input.clone();
        let n = from
            .iter()
            .zip(to)
            .zip(&self.ranges)
            .map(|((a, b), (r, _))| {
                let span = (r[1] - r[0]).max(1e-12);
                ((b - a).abs() / span * RAMP_STEPS as f64).ceil() as usize
            })
            .max()
            .unwrap_or(0)
            .clamp(1, RAMP_STEPS);
        let mut u = from.clone();
        for k in 1..=n {
            let s = k as f64 / n as f64;
            for (j, v) in u.iter_mut().enumerate() {
                *v = if k == n {
                    to[j]
                } else {
                    from[j] + s * (to[j] - from[j])
                };
            }
            self.step_once(&u).map_err(|e| e.to_string())?;
        }
        Ok(n)
    }

    /// The config path the session runs.
    pub fn config_path(&self) -> &Path {
        &self.config_path
    }

    /// Every input stepped so far as an inputs CSV (a header of input names, one row per step,
    /// shortest exact numbers): `synhand map <config> --input` on it gives the page's commands.
    pub fn inputs_csv(&self) -> String {
        let mut o = self.pipe.source().input_names().join(",");
        o.push('\n');
        for u in &self.log {
            let row: Vec<String> = u.iter().map(|v| format!("{v}")).collect();
            o.push_str(&row.join(","));
            o.push('\n');
        }
        o
    }

    fn hand_info(hand: &dyn HandKinematics, role: &str) -> Value {
        let acts: Vec<Value> = hand
            .actuators()
            .iter()
            .map(|a| json!({"name": a.name, "limits": a.limits}))
            .collect();
        let meshes: Vec<Value> = hand
            .link_meshes()
            .iter()
            .enumerate()
            .map(|(i, m)| {
                json!({"link": m.link, "url": format!("/mesh/{role}/{i}"), "format": mesh_format(m), "scale": m.scale})
            })
            .collect();
        json!({"name": hand.name(), "actuators": acts, "meshes": meshes})
    }

    /// The bytes of mesh `index` of the `source` or `target` hand, and its format (`stl`, `obj`).
    pub fn mesh_file(&self, role: &str, index: usize) -> Result<(Vec<u8>, String), String> {
        let hand = match role {
            "source" => self.pipe.source_hand(),
            "target" => self.pipe.target_hand(),
            other => return Err(format!("no hand `{other}`: source or target")),
        };
        let m = hand
            .link_meshes()
            .get(index)
            .ok_or_else(|| format!("hand `{}` has no mesh {index}", hand.name()))?;
        let bytes = std::fs::read(&m.file).map_err(|e| format!("{}: {e}", m.file.display()))?;
        Ok((bytes, mesh_format(m)))
    }

    /// The `scene` message: the two hands, the inputs and their sliders, the grasp library, the
    /// object, the program's timeline.
    pub fn scene(&self) -> Value {
        let src = self.pipe.source();
        let inputs: Vec<Value> = src
            .input_names()
            .iter()
            .zip(&self.ranges)
            .map(|(n, (r, bounded))| json!({"name": n, "lo": r[0], "hi": r[1], "bounded": bounded}))
            .collect();
        let program = self.program.as_ref().map(|p| {
            let steps: Vec<Value> = p
                .segments
                .iter()
                .zip(&p.playback.step_ends)
                .map(|(s, e)| json!({"step": s.step, "label": s.label, "kind": s.kind, "end": e}))
                .collect();
            json!({"name": p.name, "samples": p.playback.commands.len(), "steps": steps})
        });
        json!({
            "type": "scene",
            "config": self.config_path,
            "method": src.method(),
            "input_kind": format!("{:?}", src.input_kind()),
            "mapping": self.pipe.mapping().method(),
            "dt": self.pipe.dt(),
            "source": Self::hand_info(self.pipe.source_hand().as_ref(), "source"),
            "target": Self::hand_info(self.pipe.target_hand().as_ref(), "target"),
            "inputs": inputs,
            "grasps": self.library.grasps.keys().collect::<Vec<_>>(),
            "grasp_sources": self.library.sources,
            "object": self.config.object.as_ref().map(geometry::object),
            "friction": self.config.object_properties.friction_or_default(),
            "program": program,
            "live": self.live.is_some(),
        })
    }

    fn hand_state(hand: &dyn HandKinematics, q: &[f64]) -> Value {
        let mut v = match geometry::hand(hand, q) {
            Ok(g) => json!({"q": q, "geometry": g}),
            Err(e) => json!({"q": q, "geometry": null, "geometry_error": e.to_string()}),
        };
        if !hand.link_meshes().is_empty() {
            v["mesh_poses"] = json!(geometry::mesh_poses(hand, q));
        }
        v
    }

    /// Per target actuator: `clamped` where the mapping asked for a value outside its limits,
    /// `rate-limited` where the joint-speed bound held it back, else empty.
    fn flags(&self) -> Vec<&'static str> {
        let mapped = self.pipe.mapped_target();
        self.pipe
            .target_hand()
            .actuators()
            .iter()
            .zip(mapped.iter().zip(&self.command))
            .map(|(a, (m, c))| {
                if *m < a.limits[0] || *m > a.limits[1] {
                    "clamped"
                } else if m != c {
                    "rate-limited"
                } else {
                    ""
                }
            })
            .collect()
    }

    fn contacts(&self, q: &[f64]) -> Vec<Value> {
        match &self.config.object {
            Some(o) => geometry::contacts(self.pipe.target_hand().as_ref(), q, o),
            None => Vec::new(),
        }
    }

    /// The `state` message of the pipeline as it now is.
    pub fn state(&self, id: &Value, stepped: usize) -> Value {
        let target = self.pipe.target_hand();
        let mut t = Self::hand_state(target.as_ref(), &self.command);
        t["mapped"] = json!(self.pipe.mapped_target());
        t["flags"] = json!(self.flags());
        t["contacts"] = json!(self.contacts(&self.command));
        json!({
            "type": "state",
            "id": id,
            "mode": "pipeline",
            "input": self.input,
            "grasp": self.grasp,
            "steps": self.log.len(),
            "stepped": stepped,
            "report": {"clamped": self.report.clamped, "rate_limited": self.report.rate_limited},
            "source": Self::hand_state(self.pipe.source_hand().as_ref(), self.pipe.source_posture()),
            "target": t,
            "mapping_state": self.pipe.mapping().inspect(),
        })
    }

    /// Sample `index` of the program's playback as a `state` message.
    fn program_state(&self, id: &Value, index: usize) -> Result<Value, String> {
        let p = self
            .program
            .as_ref()
            .ok_or("no program: start the viewer with --program <file>")?;
        let pb = &p.playback;
        let q = pb.commands.get(index).ok_or_else(|| {
            format!(
                "frame {index}: the playback has {} samples",
                pb.commands.len()
            )
        })?;
        let k = pb.step_ends.iter().position(|&e| index <= e).unwrap_or(0);
        let seg = &p.segments[k];
        let mut t = Self::hand_state(self.pipe.target_hand().as_ref(), q);
        t["contacts"] = json!(self.contacts(q));
        Ok(json!({
            "type": "state",
            "id": id,
            "mode": "program",
            "frame": index,
            "program_step": {"step": seg.step, "label": seg.label, "kind": seg.kind},
            "source": Self::hand_state(self.pipe.source_hand().as_ref(), &pb.source_postures[index]),
            "target": t,
        }))
    }

    /// The running node's newest posture and command as a `state` message.
    fn live_state(&self, id: &Value) -> Result<Value, String> {
        let live = self
            .live
            .as_ref()
            .ok_or("not following a node: start the viewer with --live")?;
        let l = live.lock().unwrap_or_else(|p| p.into_inner()).clone();
        if let Some(e) = l.error {
            return Err(format!("cannot subscribe to the node's services: {e}"));
        }
        let (src, tgt) = (self.pipe.source_hand(), self.pipe.target_hand());
        let mut out = json!({"type": "state", "id": id, "mode": "live", "node_mode": l.mode,
                             "source": null, "target": null});
        if let Some((seq, q)) = &l.posture {
            if q.len() != src.n_actuators() {
                return Err(format!("the node's posture has {} values; the config's source hand `{}` has {} actuators: is it running this config?", q.len(), src.name(), src.n_actuators()));
            }
            out["source"] = Self::hand_state(src.as_ref(), q);
            out["posture_input_seq"] = json!(seq);
        }
        if let Some((seq, input_seq, q)) = &l.command {
            if q.len() != tgt.n_actuators() {
                return Err(format!("the node's command has {} values; the config's target hand `{}` has {} actuators: is it running this config?", q.len(), tgt.name(), tgt.n_actuators()));
            }
            let mut t = Self::hand_state(tgt.as_ref(), q);
            t["contacts"] = json!(self.contacts(q));
            out["target"] = t;
            out["command_seq"] = json!(seq);
            out["command_input_seq"] = json!(input_seq);
        }
        Ok(out)
    }

    /// Answers one message from the page: a `state`, or an `error` naming what was wrong.
    pub fn handle(&mut self, text: &str) -> Value {
        let msg: Value = match serde_json::from_str(text) {
            Ok(m) => m,
            Err(e) => return json!({"type": "error", "message": format!("not JSON: {e}")}),
        };
        let id = msg.get("id").cloned().unwrap_or(Value::Null);
        let err = |m: String| json!({"type": "error", "id": id, "message": m});
        match msg.get("type").and_then(Value::as_str) {
            Some("input") => {
                let Some(values) = msg.get("values").and_then(Value::as_array) else {
                    return err("`input` needs `values`: an array of numbers".into());
                };
                let names = self.pipe.source().input_names();
                if values.len() != names.len() {
                    return err(format!(
                        "`values` has {} numbers; the source takes {} ({names:?})",
                        values.len(),
                        names.len()
                    ));
                }
                let mut u = Vec::with_capacity(values.len());
                for (i, v) in values.iter().enumerate() {
                    match v.as_f64() {
                        Some(x) if x.is_finite() => u.push(x),
                        _ => {
                            return err(format!(
                                "`values[{i}]` ({}): expected a finite number, found {v}",
                                names[i]
                            ))
                        }
                    }
                }
                let u = self.clamp_to_sliders(&u);
                self.grasp = None;
                match self.ramp_to(&u) {
                    Ok(n) => self.state(&id, n),
                    Err(e) => err(e),
                }
            }
            Some("grasp") => {
                let Some(name) = msg.get("name").and_then(Value::as_str) else {
                    return err("`grasp` needs `name`".into());
                };
                let Some(z) = self.library.get(name).cloned() else {
                    return err(format!(
                        "no grasp `{name}` in the source's library (from {:?})",
                        self.library.sources
                    ));
                };
                let z = self.clamp_to_sliders(&z);
                match self.ramp_to(&z) {
                    Ok(n) => {
                        self.grasp = Some(name.to_string());
                        self.state(&id, n)
                    }
                    Err(e) => err(e),
                }
            }
            Some("reset") => match self.start() {
                Ok(()) => self.state(&id, 1),
                Err(e) => err(e.to_string()),
            },
            Some("frame") => match msg.get("index").and_then(Value::as_u64) {
                Some(i) => self.program_state(&id, i as usize).unwrap_or_else(err),
                None => err("`frame` needs `index`: a sample number".into()),
            },
            Some("live") => self.live_state(&id).unwrap_or_else(err),
            Some(other) => err(format!(
                "unknown message type `{other}`; expected input, grasp, reset, frame or live"
            )),
            None => err("a message needs `type`".into()),
        }
    }
}
