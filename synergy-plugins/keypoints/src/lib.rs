//! # synhand-keypoints
//!
//! The `keypoints` synergy source: 21 hand landmarks in metres (what MediaPipe Hands or a
//! motion-capture system gives) → the 20 joint angles of the paradigmatic human hand, by inverse
//! kinematics per frame. It is how a human hand drives a robot hand: `keypoints → paradigmatic
//! hand → virtual sphere → any robot` is one config.
//!
//! ```toml
//! [source]
//! hand = "paradigmatic"
//! [synergy]
//! method = "keypoints"
//! order = "mediapipe"        # or "mano"
//! frame = "align"            # or "hand": landmarks already in the hand's base frame; or
//!                            # "wrist-pose": any frame, the wrist's pose as 7 more inputs
//! # calibration = [...]      # one open-hand frame (63 values, the input's order), per-user scaling
//! # synergies = 5            # project onto the first Santello synergies
//! # model = "pca.json"       # ... or onto a synergy model of the paradigmatic hand's
//! ```
//!
//! Per frame:
//! 1. **Order**: MediaPipe's (wrist; thumb CMC, MCP, IP, tip; index MCP, PIP, DIP, tip; middle;
//!    ring; pinky), or MANO's as manopth gives its 21 joints (wrist; index, middle, pinky, ring,
//!    thumb, three joints each from the palm out; then the tips of thumb, index, middle, ring,
//!    pinky), reordered to MediaPipe's.
//! 2. **Frame** (`align`): the rotation that best carries the user's palm points (wrist and the
//!    four finger MCPs) onto the model's (Kabsch), about their centroids, so landmarks may come in
//!    any frame (a camera's, a mocap room's) and no wrist pose is needed; `hand`: the landmarks
//!    are taken as they are, in the paradigmatic hand's base frame; `wrist-pose`: the input
//!    carries, after the landmarks, the pose of the hand's base frame in theirs (position, then a
//!    unit quaternion `w, x, y, z`: what a mocap system's wrist marker or a tracker's hand pose
//!    gives), and each frame's landmarks are carried into the hand's frame by it.
//! 3. **Scaling**: each finger is rebuilt from the model's joint at its base, bone by bone, along
//!    the user's bone directions, each bone scaled by `L_model / L_user`. `L_user` comes from the
//!    calibration frame when one is given (one open-hand frame: per-user scaling), else from the
//!    frame itself.
//! 4. **IK**: damped least squares (Levenberg–Marquardt) on the three moving landmarks of each
//!    finger (12 residuals, its 4 joints; the fingers are independent), warm-started from the last
//!    frame (the first from the Santello mean posture), each iterate projected into the hand's limits. `q ← clamp(q + (JᵀJ + λI)⁻¹ Jᵀ (t − p(q)))`
//!    until the step is below `tolerance` or `iterations` are spent.
//! 5. Optionally, the posture is **projected** onto the first `synergies` Santello synergies,
//!    or onto a synergy model of the paradigmatic hand that `model` names (a PCA fitted by
//!    `synhand fit`, any `{actuators, mean, basis}`; its first `synergies` when given)
//!    (`z = E⁺(q − q̄)`, posture `q̄ + E z`); else the synergy coordinates are the joint angles
//!    themselves (`S = I`).
//!
//! One frame allocates nothing (fixed-size nalgebra for the 3-D and 4 × 4 algebra; the landmark
//! Jacobian lives in a buffer made once). A frame whose palm is degenerate (its points closer
//! than 1 mm, or on one line) or whose bones have no length is refused with an error, so the
//! node counts it and keeps its last command.

use faer::Mat;
use nalgebra::{Matrix3, Matrix4, Point3, Vector3, Vector4};
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use synhand_core::error::{Error, SynergyError};
use synhand_core::registry::{Plugin, Registry, SynergyContext};
use synhand_core::tree::ReferencePointSpec;
use synhand_core::{HandKinematics, InputKind, KinematicTree, LinearSynergies, SynergySource};

/// The number of landmarks.
pub const N_LANDMARKS: usize = 21;

/// MediaPipe Hands' landmark names, in its order.
pub const MEDIAPIPE_NAMES: [&str; N_LANDMARKS] = [
    "wrist",
    "thumb_cmc",
    "thumb_mcp",
    "thumb_ip",
    "thumb_tip",
    "index_mcp",
    "index_pip",
    "index_dip",
    "index_tip",
    "middle_mcp",
    "middle_pip",
    "middle_dip",
    "middle_tip",
    "ring_mcp",
    "ring_pip",
    "ring_dip",
    "ring_tip",
    "pinky_mcp",
    "pinky_pip",
    "pinky_dip",
    "pinky_tip",
];

/// MANO's joint order (manopth: the 16 joints wrist, index 1-3, middle 1-3, pinky 1-3, ring 1-3,
/// thumb 1-3, then the fingertips thumb, index, middle, ring, pinky), as MediaPipe indices.
pub const MANO_TO_MEDIAPIPE: [usize; N_LANDMARKS] = [
    0, 5, 6, 7, 9, 10, 11, 17, 18, 19, 13, 14, 15, 1, 2, 3, 4, 8, 12, 16, 20,
];

/// The order the landmarks arrive in.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum Order {
    #[default]
    Mediapipe,
    Mano,
}

/// The frame the landmarks are in.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum Frame {
    /// Any frame: the palm is aligned onto the model's each frame (Kabsch).
    #[default]
    Align,
    /// The paradigmatic hand's base frame (metres).
    Hand,
    /// Any frame, with the wrist's pose in it given after the landmarks (7 more inputs: the
    /// position of the paradigmatic hand's base frame, then its orientation as a unit quaternion
    /// `w, x, y, z`): each frame's landmarks are carried into the hand's frame by that pose.
    #[serde(rename = "wrist-pose")]
    WristPose,
}

/// The names of the wrist-pose inputs of `frame = "wrist-pose"`, after the landmarks'.
pub const WRIST_POSE_NAMES: [&str; 7] = [
    "wrist_pose_x",
    "wrist_pose_y",
    "wrist_pose_z",
    "wrist_pose_qw",
    "wrist_pose_qx",
    "wrist_pose_qy",
    "wrist_pose_qz",
];

/// Parameters of the `keypoints` section.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct KeypointsParams {
    #[serde(default)]
    pub order: Order,
    #[serde(default)]
    pub frame: Frame,
    /// One open-hand frame (63 values in the input's order, metres): per-user bone lengths.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<Vec<f64>>,
    /// Project onto the first `synergies` Santello synergies (1-15), or, with `model`, onto the
    /// first `synergies` of that model's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub synergies: Option<usize>,
    /// A linear synergy model of the paradigmatic hand to project onto instead of Santello's (a
    /// JSON file relative to the config: a PCA model as `synhand fit` writes it, or
    /// `{ "actuators", "mean", "basis" }`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    /// Most IK iterations per frame.
    #[serde(default = "iterations")]
    pub iterations: usize,
    /// The IK stops when no joint moves by more than this, rad.
    #[serde(default = "tolerance")]
    pub tolerance: f64,
    /// The damping λ of the normal equations, m² (it shapes the path, not the answer).
    #[serde(default = "damping")]
    pub damping: f64,
    /// μ of the prior `μ |q − q_prev|²` added to the landmark residuals, m²/rad²: how strongly a
    /// frame stays near the last one where the landmarks leave joints nearly undetermined (the
    /// thumb's TM abduction when it is flexed, straight fingers' abduction). 0: none.
    #[serde(default = "prior")]
    pub prior: f64,
}

fn iterations() -> usize {
    50
}
fn tolerance() -> f64 {
    1e-9
}
fn damping() -> f64 {
    1e-7
}
fn prior() -> f64 {
    0.0
}

impl Default for KeypointsParams {
    fn default() -> Self {
        Self {
            order: Order::default(),
            frame: Frame::default(),
            calibration: None,
            synergies: None,
            model: None,
            iterations: iterations(),
            tolerance: tolerance(),
            damping: damping(),
            prior: prior(),
        }
    }
}

/// The five fingers as the paradigmatic hand names them, in MediaPipe's finger order.
const FINGERS: [&str; 5] = ["thumb", "index", "middle", "ring", "little"];

/// Per finger, its four landmarks (MediaPipe indices): base joint, two middle joints, tip.
const CHAINS: [[usize; 4]; 5] = [
    [1, 2, 3, 4],
    [5, 6, 7, 8],
    [9, 10, 11, 12],
    [13, 14, 15, 16],
    [17, 18, 19, 20],
];

/// The largest joint step of one IK iteration, rad.
const MAX_STEP: f64 = 0.2;

/// The palm points aligned in `frame = "align"`: wrist, thumb CMC and the four finger MCPs.
const PALM: [usize; 6] = [0, 1, 5, 9, 13, 17];

/// The landmark model: the paradigmatic hand with one reference point per finger landmark.
fn landmark_tree(hand: &dyn HandKinematics) -> Result<KinematicTree, Error> {
    let mut t = synhand_hand_syngrasp::shipped("paradigmatic", &Default::default())
        .expect("the paradigmatic hand is shipped")?;
    let names: Vec<&str> = hand.actuators().iter().map(|a| a.name.as_str()).collect();
    let own: Vec<String> = t.actuators().iter().map(|a| a.name.clone()).collect();
    if names != own.iter().map(String::as_str).collect::<Vec<_>>() {
        return Err(SynergyError::Fit {
            source_name: "keypoints".into(),
            message: format!(
                "keypoints drive the paradigmatic hand; the source hand `{}` has other joints. Use [source] hand = \"paradigmatic\"",
                hand.name()
            ),
        }
        .into());
    }
    let mut specs = Vec::with_capacity(20);
    for f in FINGERS {
        for link in ["link1", "link3", "link4", "tip"] {
            specs.push(ReferencePointSpec {
                name: Some(format!("{f}_{link}")),
                link: format!("{f}_{link}"),
                offset: [0.0; 3],
            });
        }
    }
    t.set_reference_points(&specs)?;
    Ok(t)
}

/// The inverse kinematics of the landmarks, with every buffer it needs.
pub struct LandmarkIk {
    tree: KinematicTree,
    /// `[lower, upper]` per actuator.
    limits: Vec<[f64; 2]>,
    /// Per finger, its 4 actuator indices.
    columns: [[usize; 4]; 5],
    /// Model landmark positions at q = 0 (the bases do not move), MediaPipe order.
    model_zero: [Point3<f64>; N_LANDMARKS],
    /// Model bone lengths per finger (base→j1, j1→j2, j2→tip).
    model_bones: [[f64; 3]; 5],
    /// Calibrated user bone lengths, where calibrated.
    user_bones: Option<[[f64; 3]; 5]>,
    frame: Frame,
    iterations: usize,
    tolerance: f64,
    damping: f64,
    points: Vec<Point3<f64>>,
    jac: Mat<f64>,
    targets: [Point3<f64>; N_LANDMARKS],
    /// The last frame's solution (the warm start).
    q: Vec<f64>,
    /// Where a cold start begins.
    start: Vec<f64>,
    /// The posture this frame's prior pulls towards (where it started).
    q_prior: Vec<f64>,
    /// μ, m²/rad².
    prior: f64,
    /// Iterations the last frame took (the most over the fingers).
    pub last_iterations: usize,
}

fn ik_err(message: impl Into<String>) -> SynergyError {
    SynergyError::Fit {
        source_name: "keypoints".into(),
        message: message.into(),
    }
}

impl LandmarkIk {
    /// The IK for `hand` (the paradigmatic hand, whose limits it keeps).
    pub fn new(hand: &dyn HandKinematics, params: &KeypointsParams) -> Result<Self, Error> {
        let tree = landmark_tree(hand)?;
        let n = tree.n_actuators();
        let mut columns = [[0usize; 4]; 5];
        for (f, name) in FINGERS.iter().enumerate() {
            let idx: Vec<usize> = tree
                .actuators()
                .iter()
                .enumerate()
                .filter(|(_, a)| a.name.starts_with(&format!("{name}_")))
                .map(|(i, _)| i)
                .collect();
            if idx.len() != 4 {
                return Err(ik_err(format!(
                    "finger `{name}` has {} joints, expected 4",
                    idx.len()
                ))
                .into());
            }
            columns[f].copy_from_slice(&idx);
        }
        let mut points = vec![Point3::origin(); 20];
        let mut jac = Mat::zeros(60, n);
        tree.reference_kinematics(&vec![0.0; n], &mut points, jac.as_mut())?;
        let mut model_zero = [Point3::origin(); N_LANDMARKS];
        model_zero[0] = Point3::from(tree.base().translation.vector);
        for (f, chain) in CHAINS.iter().enumerate() {
            for (k, &lm) in chain.iter().enumerate() {
                model_zero[lm] = points[4 * f + k];
            }
        }
        let mut model_bones = [[0.0; 3]; 5];
        for (f, chain) in CHAINS.iter().enumerate() {
            for k in 0..3 {
                model_bones[f][k] = (model_zero[chain[k + 1]] - model_zero[chain[k]]).norm();
            }
        }
        let limits: Vec<[f64; 2]> = hand.actuators().iter().map(|a| a.limits).collect();
        let start = synhand_santello::santello_synergies()?
            .mean()
            .iter()
            .zip(&limits)
            .map(|(m, l)| m.clamp(l[0], l[1]))
            .collect();
        let mut ik = Self {
            tree,
            limits,
            columns,
            model_zero,
            model_bones,
            user_bones: None,
            frame: params.frame,
            iterations: params.iterations.max(1),
            tolerance: params.tolerance,
            damping: params.damping,
            points,
            jac,
            targets: [Point3::origin(); N_LANDMARKS],
            q: vec![0.0; n],
            start,
            q_prior: vec![0.0; n],
            prior: params.prior,
            last_iterations: 0,
        };
        ik.reset();
        Ok(ik)
    }

    /// The model's landmarks at actuator values `q` (MediaPipe order, the hand's base frame):
    /// what an ideal tracker would report for the paradigmatic hand.
    pub fn model_landmarks(
        &mut self,
        q: &[f64],
    ) -> Result<[Point3<f64>; N_LANDMARKS], SynergyError> {
        self.tree
            .reference_kinematics(q, &mut self.points, self.jac.as_mut())
            .map_err(|e| ik_err(e.to_string()))?;
        let mut out = self.model_zero;
        for (f, chain) in CHAINS.iter().enumerate() {
            for (k, &lm) in chain.iter().enumerate() {
                out[lm] = self.points[4 * f + k];
            }
        }
        Ok(out)
    }

    /// Back to the start: the next frame is solved from the Santello mean posture (a relaxed
    /// human hand, clamped into the limits) instead of the last frame's solution.
    pub fn reset(&mut self) {
        self.q.copy_from_slice(&self.start);
    }

    /// Sets per-user bone lengths from one open-hand frame (MediaPipe order).
    pub fn calibrate(&mut self, open: &[Point3<f64>; N_LANDMARKS]) -> Result<(), SynergyError> {
        check_palm(open)?;
        let mut b = [[0.0; 3]; 5];
        for (f, chain) in CHAINS.iter().enumerate() {
            for k in 0..3 {
                b[f][k] = bone(open, chain[k], chain[k + 1])?;
            }
        }
        self.user_bones = Some(b);
        Ok(())
    }

    /// Solves one frame (MediaPipe order) into `q` (the hand's actuators).
    pub fn solve(
        &mut self,
        lm: &[Point3<f64>; N_LANDMARKS],
        q: &mut [f64],
    ) -> Result<(), SynergyError> {
        check_palm(lm)?;
        // 2. the frame
        let (rot, from, to) = match self.frame {
            // `wrist-pose` landmarks arrive here already carried into the hand's frame
            Frame::Hand | Frame::WristPose => {
                (Matrix3::identity(), Vector3::zeros(), Vector3::zeros())
            }
            Frame::Align => {
                let (r, c_user, c_model) = kabsch(lm, &self.model_zero);
                (r, c_user, c_model)
            }
        };
        let x = |i: usize| -> Vector3<f64> { rot * (lm[i].coords - from) + to };
        // 3. the fingers rebuilt from the model's bases along the user's bones
        for (f, chain) in CHAINS.iter().enumerate() {
            let mut t = self.model_zero[chain[0]].coords;
            self.targets[chain[0]] = Point3::from(t);
            for k in 0..3 {
                let d = x(chain[k + 1]) - x(chain[k]);
                let len = d.norm();
                if len.is_nan() || len <= 1e-5 {
                    return Err(ik_err(format!(
                        "landmarks `{}` and `{}` coincide: the frame has no bone between them",
                        MEDIAPIPE_NAMES[chain[k]],
                        MEDIAPIPE_NAMES[chain[k + 1]]
                    )));
                }
                let user = self.user_bones.map_or(len, |b| b[f][k]);
                t += d * (self.model_bones[f][k] / user);
                self.targets[chain[k + 1]] = Point3::from(t);
            }
        }
        // 4. damped least squares per finger, warm-started
        self.q_prior.copy_from_slice(&self.q);
        let mut active = [true; 5];
        let mut iters = 0;
        for _ in 0..self.iterations {
            if !active.iter().any(|a| *a) {
                break;
            }
            iters += 1;
            self.tree
                .reference_kinematics(&self.q, &mut self.points, self.jac.as_mut())
                .map_err(|e| ik_err(e.to_string()))?;
            for f in 0..5 {
                if !active[f] {
                    continue;
                }
                let cols = self.columns[f];
                let mut jtj = Matrix4::<f64>::zeros();
                let mut jtr = Vector4::<f64>::zeros();
                for (k, &lm) in CHAINS[f].iter().enumerate().skip(1) {
                    let p = 4 * f + k;
                    let r = self.targets[lm] - self.points[p];
                    for a in 0..3 {
                        let row = 3 * p + a;
                        let j = Vector4::new(
                            self.jac[(row, cols[0])],
                            self.jac[(row, cols[1])],
                            self.jac[(row, cols[2])],
                            self.jac[(row, cols[3])],
                        );
                        jtj += j * j.transpose();
                        jtr += j * r[a];
                    }
                }
                // the prior: μ |q − q_prior|² (the last frame's solution, or the cold start)
                for (d, &c) in cols.iter().enumerate() {
                    jtj[(d, d)] += self.damping + self.prior;
                    jtr[d] -= self.prior * (self.q[c] - self.q_prior[c]);
                }
                let mut step = match jtj.cholesky() {
                    Some(c) => c.solve(&jtr),
                    None => {
                        active[f] = false;
                        continue;
                    }
                };
                // A trust region: far from the solution a Gauss-Newton step can leap to the
                // mirror-image branch of a two-axis joint (the same landmarks, the joint turned
                // by π); no joint moves more than MAX_STEP per iteration.
                let big = step.amax();
                if big > MAX_STEP {
                    step *= MAX_STEP / big;
                }
                let mut moved = 0.0f64;
                for (d, &c) in cols.iter().enumerate() {
                    let l = self.limits[c];
                    let new = (self.q[c] + step[d]).clamp(l[0], l[1]);
                    moved = moved.max((new - self.q[c]).abs());
                    self.q[c] = new;
                }
                if moved <= self.tolerance {
                    active[f] = false;
                }
            }
        }
        self.last_iterations = iters;
        q.copy_from_slice(&self.q);
        Ok(())
    }
}

fn bone(lm: &[Point3<f64>; N_LANDMARKS], a: usize, b: usize) -> Result<f64, SynergyError> {
    let l = (lm[b] - lm[a]).norm();
    if l > 1e-5 {
        Ok(l)
    } else {
        Err(ik_err(format!(
            "landmarks `{}` and `{}` coincide: the frame has no bone between them",
            MEDIAPIPE_NAMES[a], MEDIAPIPE_NAMES[b]
        )))
    }
}

/// Refuses a palm that cannot give a frame: its points within 1 mm of each other, or on a line.
fn check_palm(lm: &[Point3<f64>; N_LANDMARKS]) -> Result<(), SynergyError> {
    let (w, i, p) = (lm[0], lm[5], lm[17]);
    let a = (i - w).cross(&(p - w)).norm() / 2.0;
    let span = (i - w).norm().max((p - w).norm()).max((p - i).norm());
    if span.is_nan() || span <= 1e-3 || a.is_nan() || a <= 1e-7 {
        return Err(ik_err(format!(
            "degenerate landmarks: the palm (wrist, index MCP, pinky MCP) spans {:.2} mm and {:.2} mm², not a hand",
            span * 1e3,
            a * 1e6
        )));
    }
    Ok(())
}

/// The rotation `R` minimising `Σ |R (u_i − ū) − (m_i − m̄)|²` over the palm points (Kabsch),
/// with both centroids.
fn kabsch(
    user: &[Point3<f64>; N_LANDMARKS],
    model: &[Point3<f64>; N_LANDMARKS],
) -> (Matrix3<f64>, Vector3<f64>, Vector3<f64>) {
    let n = PALM.len() as f64;
    let cu = PALM.iter().map(|&i| user[i].coords).sum::<Vector3<f64>>() / n;
    let cm = PALM.iter().map(|&i| model[i].coords).sum::<Vector3<f64>>() / n;
    let mut h = Matrix3::<f64>::zeros();
    for &i in &PALM {
        h += (user[i].coords - cu) * (model[i].coords - cm).transpose();
    }
    (synhand_core::linalg::kabsch_rotation(&h), cu, cm)
}

/// The `keypoints` synergy source.
pub struct KeypointsSource {
    ik: LandmarkIk,
    order: Order,
    frame: Frame,
    names: Vec<String>,
    projection: Option<LinearSynergies>,
    q: Vec<f64>,
    lm: [Point3<f64>; N_LANDMARKS],
}

/// The input names: `<landmark>_x`, `_y`, `_z` for each landmark in the input's order, then,
/// for `frame = "wrist-pose"`, [`WRIST_POSE_NAMES`].
pub fn input_names(order: Order, frame: Frame) -> Vec<String> {
    let pose: &[&str] = if frame == Frame::WristPose {
        &WRIST_POSE_NAMES
    } else {
        &[]
    };
    (0..N_LANDMARKS)
        .flat_map(|i| {
            let mp = match order {
                Order::Mediapipe => i,
                Order::Mano => MANO_TO_MEDIAPIPE[i],
            };
            ["x", "y", "z"].map(|c| format!("{}_{c}", MEDIAPIPE_NAMES[mp]))
        })
        .chain(pose.iter().map(|n| n.to_string()))
        .collect()
}

impl KeypointsSource {
    pub fn new(hand: &Arc<dyn HandKinematics>, params: &KeypointsParams) -> Result<Self, Error> {
        let mut ik = LandmarkIk::new(hand.as_ref(), params)?;
        if params.model.is_some() {
            return Err(ik_err(
                "`model` is read by the plugin's factory, relative to the config; load it and call KeypointsSource::set_projection",
            )
            .into());
        }
        let projection = match params.synergies {
            None => None,
            Some(k) => Some(synhand_santello::santello_synergies()?.truncated(k)?),
        };
        let mut s = Self {
            order: params.order,
            frame: params.frame,
            names: input_names(params.order, params.frame),
            projection,
            q: vec![0.0; hand.n_actuators()],
            lm: [Point3::origin(); N_LANDMARKS],
            ik: {
                ik.reset();
                ik
            },
        };
        if let Some(c) = &params.calibration {
            if c.len() != 3 * N_LANDMARKS || c.iter().any(|v| !v.is_finite()) {
                return Err(ik_err(format!(
                    "calibration: expected {} finite values (one open-hand frame, the input's order), found {}",
                    3 * N_LANDMARKS,
                    c.len()
                ))
                .into());
            }
            s.read(c);
            let lm = s.lm;
            s.ik.calibrate(&lm)?;
        }
        Ok(s)
    }

    /// Projects each frame's posture onto `synergies` (`z = E⁺(q − q̄)`, posture `q̄ + E z`),
    /// a linear model of the source hand (its actuators, by name and order).
    pub fn set_projection(&mut self, synergies: LinearSynergies) -> Result<(), Error> {
        let own = self.ik.tree.actuators();
        if synergies.actuators().len() != own.len()
            || synergies
                .actuators()
                .iter()
                .zip(own)
                .any(|(a, b)| *a != b.name)
        {
            return Err(ik_err(format!(
                "the synergy model is of a hand with joints [{}], not the paradigmatic hand's [{}]",
                synergies.actuators().join(", "),
                own.iter()
                    .map(|a| a.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
            .into());
        }
        self.projection = Some(synergies);
        Ok(())
    }

    /// The IK inside (for its model landmarks and iteration counts).
    pub fn ik(&mut self) -> &mut LandmarkIk {
        &mut self.ik
    }

    /// Carries `self.lm` into the hand's frame by the wrist pose `[x, y, z, qw, qx, qy, qz]`
    /// (the hand's base frame in the landmarks' frame).
    fn to_hand_frame(&mut self, pose: &[f64]) -> Result<(), SynergyError> {
        use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
        let q = Quaternion::new(pose[3], pose[4], pose[5], pose[6]);
        let n = q.norm();
        if !(n.is_finite() && (n - 1.0).abs() <= 1e-3) {
            return Err(ik_err(format!(
                "the wrist pose's quaternion has norm {n}; expected a unit quaternion (w, x, y, z)"
            )));
        }
        let pose = Isometry3::from_parts(
            Translation3::new(pose[0], pose[1], pose[2]),
            UnitQuaternion::new_normalize(q),
        );
        for p in self.lm.iter_mut() {
            *p = pose.inverse_transform_point(p);
        }
        Ok(())
    }

    /// Reads an input into `self.lm` in MediaPipe order.
    fn read(&mut self, input: &[f64]) {
        for i in 0..N_LANDMARKS {
            let mp = match self.order {
                Order::Mediapipe => i,
                Order::Mano => MANO_TO_MEDIAPIPE[i],
            };
            self.lm[mp] = Point3::new(input[3 * i], input[3 * i + 1], input[3 * i + 2]);
        }
    }
}

impl SynergySource for KeypointsSource {
    fn method(&self) -> &str {
        "keypoints"
    }
    fn input_kind(&self) -> InputKind {
        InputKind::Keypoints
    }
    fn input_names(&self) -> &[String] {
        &self.names
    }
    fn synergy_dim(&self) -> usize {
        self.projection
            .as_ref()
            .map_or(self.q.len(), |p| p.synergy_dim())
    }
    fn posture_dim(&self) -> usize {
        self.q.len()
    }

    fn decode(
        &mut self,
        input: &[f64],
        z: &mut [f64],
        posture: &mut [f64],
    ) -> Result<(), SynergyError> {
        synhand_core::synergy::check_dim("keypoints", "input", input.len(), self.names.len())?;
        self.read(input);
        if self.frame == Frame::WristPose {
            self.to_hand_frame(&input[3 * N_LANDMARKS..])?;
        }
        let lm = self.lm;
        self.ik.solve(&lm, &mut self.q)?;
        match &self.projection {
            None => {
                z.copy_from_slice(&self.q);
                posture.copy_from_slice(&self.q);
            }
            Some(p) => {
                p.encode(&self.q, z)?;
                p.reconstruct(z, posture);
            }
        }
        Ok(())
    }

    fn encode(&self, posture: &[f64], z: &mut [f64]) -> Result<(), SynergyError> {
        match &self.projection {
            None => {
                z.copy_from_slice(posture);
                Ok(())
            }
            Some(p) => p.encode(posture, z),
        }
    }

    fn synergy_matrix(&self, z: &[f64], mut s: faer::MatMut<'_, f64>) -> Result<(), SynergyError> {
        match &self.projection {
            Some(p) => p.synergy_matrix(z, s),
            None => {
                for r in 0..s.nrows() {
                    for c in 0..s.ncols() {
                        s[(r, c)] = if r == c { 1.0 } else { 0.0 };
                    }
                }
                Ok(())
            }
        }
    }

    fn synergy_matrix_is_constant(&self) -> bool {
        true
    }

    fn reset(&mut self) {
        self.ik.reset();
    }
}

/// Registers `keypoints`.
pub struct KeypointsPlugin;

impl Plugin for KeypointsPlugin {
    fn build(&self, registry: &mut Registry) {
        registry
            .describe_params::<KeypointsParams>(synhand_core::SectionKind::Synergy, "keypoints");
        registry.register_synergy(
            "keypoints",
            "21 hand landmarks (MediaPipe or MANO order, metres) to the paradigmatic hand's joints by inverse kinematics",
            Box::new(|ctx: &SynergyContext<'_>| {
                let mut p: KeypointsParams = ctx.section.params()?;
                let model = p.model.take();
                let k = p.synergies.take_if(|_| model.is_some());
                let mut s =
                    KeypointsSource::new(ctx.hand, &p).map_err(|e| ctx.section.locate(e))?;
                if let Some(file) = model {
                    let v: serde_json::Value =
                        ctx.section
                            .read_json_model("model", &file, "a synergy model")?;
                    let m: synhand_core::LinearSynergiesModel =
                        serde_json::from_value(v.get("synergies").cloned().unwrap_or(v)).map_err(
                            |e| {
                                ctx.section.error(
                                    "model",
                                    format!("{file}: not a linear synergy model (actuators, mean, basis): {e}"),
                                )
                            },
                        )?;
                    let mut lin = LinearSynergies::from_model("keypoints", m)
                        .map_err(|e| ctx.section.error("model", format!("{file}: {e}")))?;
                    if let Some(k) = k {
                        lin = lin
                            .truncated(k)
                            .map_err(|e| ctx.section.error("synergies", e.to_string()))?;
                    }
                    s.set_projection(lin)
                        .map_err(|e| ctx.section.error("model", e.to_string()))?;
                }
                Ok(Box::new(s) as Box<dyn SynergySource>)
            }),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Rotation3, Translation3};
    use synhand_core::rng::Rng;

    fn hand() -> Arc<dyn HandKinematics> {
        Arc::new(
            synhand_hand_syngrasp::shipped("paradigmatic", &Default::default())
                .unwrap()
                .unwrap(),
        )
    }

    /// A human-like posture: finger abduction within ±0.4 rad, flexions 0–1.5 rad, the thumb
    /// about the Santello mean.
    fn posture(rng: &mut Rng) -> Vec<f64> {
        let mut q = vec![0.0; 20];
        let thumb = [(-1.3, -0.2), (0.8, 2.0), (-0.8, 0.3), (0.0, 1.0)];
        for (j, (lo, hi)) in thumb.iter().enumerate() {
            q[j] = lo + (hi - lo) * rng.uniform();
        }
        for f in 1..5 {
            q[4 * f] = -0.4 + 0.8 * rng.uniform();
            for k in 1..4 {
                q[4 * f + k] = 1.5 * rng.uniform();
            }
        }
        q
    }

    fn flat(
        lm: &[Point3<f64>; N_LANDMARKS],
        pose: &nalgebra::Isometry3<f64>,
        scale: f64,
    ) -> Vec<f64> {
        lm.iter()
            .flat_map(|p| {
                let x = pose * Point3::from(p.coords * scale);
                [x.x, x.y, x.z]
            })
            .collect()
    }

    fn rms_deg(a: &[f64], b: &[f64]) -> f64 {
        (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64)
            .sqrt()
            .to_degrees()
    }

    #[test]
    fn landmarks_of_the_model_invert_to_its_joints_in_any_frame() {
        let h = hand();
        let mut src = KeypointsSource::new(&h, &KeypointsParams::default()).unwrap();
        let mut rng = Rng::new(11);
        let (mut z, mut q) = (vec![0.0; 20], vec![0.0; 20]);
        let mut worst = 0.0f64;
        for _ in 0..200 {
            let truth = posture(&mut rng);
            let lm = src.ik().model_landmarks(&truth).unwrap();
            // a camera's frame: rotated, moved, and a larger hand (1.3x)
            let axis = nalgebra::Unit::new_normalize(Vector3::new(
                rng.normal(),
                rng.normal(),
                rng.normal(),
            ));
            let pose = nalgebra::Isometry3::from_parts(
                Translation3::new(rng.normal(), rng.normal(), 0.5 + rng.uniform()),
                nalgebra::UnitQuaternion::from_axis_angle(&axis, 3.0 * rng.uniform()),
            );
            src.reset();
            src.decode(&flat(&lm, &pose, 1.3), &mut z, &mut q).unwrap();
            worst = worst.max(rms_deg(&q, &truth));
        }
        assert!(worst < 0.5, "worst RMS {worst} deg");
    }

    #[test]
    fn a_wrist_pose_carries_world_landmarks_into_the_hand_frame() {
        let h = hand();
        let mut in_hand = KeypointsSource::new(
            &h,
            &KeypointsParams {
                frame: Frame::Hand,
                ..Default::default()
            },
        )
        .unwrap();
        let mut posed = KeypointsSource::new(
            &h,
            &KeypointsParams {
                frame: Frame::WristPose,
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(posed.input_dim(), 70);
        assert_eq!(posed.input_names()[63], "wrist_pose_x");
        let mut rng = Rng::new(11);
        let (mut z, mut q, mut q2) = (vec![0.0; 20], vec![0.0; 20], vec![0.0; 20]);
        for _ in 0..20 {
            let truth = posture(&mut rng);
            let lm = in_hand.ik().model_landmarks(&truth).unwrap();
            let axis = nalgebra::Unit::new_normalize(Vector3::new(
                rng.normal(),
                rng.normal(),
                rng.normal(),
            ));
            let rot = nalgebra::UnitQuaternion::from_axis_angle(&axis, 3.0 * rng.uniform());
            let pose = nalgebra::Isometry3::from_parts(
                Translation3::new(rng.normal(), rng.normal(), 0.5 + rng.uniform()),
                rot,
            );
            let mut u = flat(&lm, &pose, 1.0);
            let (t, r) = (pose.translation.vector, rot.quaternion());
            u.extend_from_slice(&[t.x, t.y, t.z, r.w, r.i, r.j, r.k]);
            posed.decode(&u, &mut z, &mut q).unwrap();
            in_hand
                .decode(
                    &flat(&lm, &nalgebra::Isometry3::identity(), 1.0),
                    &mut z,
                    &mut q2,
                )
                .unwrap();
            assert!(rms_deg(&q, &q2) < 1e-6, "{q:?} vs {q2:?}");
            assert!(rms_deg(&q, &truth) < 0.5);
            // a pose that is not a rotation, and a frame without its pose, are refused
            u[66] = 2.0;
            let e = posed.decode(&u, &mut z, &mut q).unwrap_err().to_string();
            assert!(e.contains("unit quaternion"), "{e}");
            assert!(posed.decode(&u[..63], &mut z, &mut q).is_err());
        }
    }

    #[test]
    fn noisy_landmarks_and_sequences() {
        let h = hand();
        let mut src = KeypointsSource::new(&h, &KeypointsParams::default()).unwrap();
        let mut rng = Rng::new(5);
        let (mut z, mut q) = (vec![0.0; 20], vec![0.0; 20]);
        // 2 mm of noise on every landmark (a good tracker), cold start each frame
        let mut per = [0.0f64; 20];
        let mut frames = Vec::new();
        for _ in 0..200 {
            let truth = posture(&mut rng);
            let mut lm = src.ik().model_landmarks(&truth).unwrap();
            for p in lm.iter_mut() {
                *p += Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 0.002;
            }
            src.reset();
            src.decode(
                &flat(&lm, &nalgebra::Isometry3::identity(), 1.0),
                &mut z,
                &mut q,
            )
            .unwrap();
            for j in 0..20 {
                per[j] += (q[j] - truth[j]).powi(2) / 200.0;
            }
            frames.push(rms_deg(&q, &truth));
        }
        frames.sort_by(f64::total_cmp);
        let per: Vec<f64> = per.iter().map(|v| v.sqrt().to_degrees()).collect();
        eprintln!(
            "2 mm noise: per-frame joint RMS median {:.1} deg, 90th percentile {:.1} deg; per joint {:?}",
            frames[100],
            frames[180],
            per.iter().map(|v| v.round()).collect::<Vec<_>>()
        );
        // documented (README, "Hand keypoints"): median 11.3 deg, 90th percentile 18.3 deg, the thumb's TM abduction
        // (near-singular when the thumb is flexed) and the DIPs (short distal bones) worst
        assert!(frames[100] < 13.0 && frames[180] < 21.0, "{frames:?}");
        // the well-determined joints: the four fingers' MCP flexion within 8 deg RMS, PIP within 12
        for f in 1..5 {
            assert!(per[4 * f + 1] < 8.0 && per[4 * f + 2] < 12.0, "{per:?}");
        }
        // a smooth landmark sequence gives a smooth joint trajectory, warm-started
        let (a, b) = (posture(&mut rng), posture(&mut rng));
        src.reset();
        let mut prev: Option<Vec<f64>> = None;
        let mut worst_jump = 0.0f64;
        for i in 0..=200 {
            let s = i as f64 / 200.0;
            let truth: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x + s * (y - x)).collect();
            let lm = src.ik().model_landmarks(&truth).unwrap();
            src.decode(
                &flat(&lm, &nalgebra::Isometry3::identity(), 1.0),
                &mut z,
                &mut q,
            )
            .unwrap();
            assert!(rms_deg(&q, &truth) < 0.5);
            if let Some(p) = &prev {
                let jump = q
                    .iter()
                    .zip(p)
                    .map(|(x, y)| (x - y).abs())
                    .fold(0.0, f64::max);
                worst_jump = worst_jump.max(jump);
            }
            prev = Some(q.clone());
        }
        let max_true = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs() / 200.0)
            .fold(0.0, f64::max);
        assert!(
            worst_jump < 3.0 * max_true + 1e-3,
            "jump {worst_jump} vs {max_true}"
        );
    }

    #[test]
    fn mano_order_and_calibration() {
        let h = hand();
        let mut mp = KeypointsSource::new(&h, &KeypointsParams::default()).unwrap();
        let mut rng = Rng::new(2);
        let truth = posture(&mut rng);
        let lm = mp.ik().model_landmarks(&truth).unwrap();
        let open = mp.ik().model_landmarks(&[0.0; 20]).unwrap();
        let big = |l: &[Point3<f64>; N_LANDMARKS]| flat(l, &nalgebra::Isometry3::identity(), 1.2);
        // MANO: the same landmarks in MANO's order
        let mut mano_in = vec![0.0; 63];
        let flat_mp = big(&lm);
        for i in 0..N_LANDMARKS {
            let m = MANO_TO_MEDIAPIPE[i];
            mano_in[3 * i..3 * i + 3].copy_from_slice(&flat_mp[3 * m..3 * m + 3]);
        }
        let mut mano = KeypointsSource::new(
            &h,
            &KeypointsParams {
                order: Order::Mano,
                ..Default::default()
            },
        )
        .unwrap();
        let (mut z, mut q1, mut q2) = (vec![0.0; 20], vec![0.0; 20], vec![0.0; 20]);
        mp.decode(&flat_mp, &mut z, &mut q1).unwrap();
        mano.decode(&mano_in, &mut z, &mut q2).unwrap();
        assert!(rms_deg(&q1, &q2) < 1e-6);
        assert_eq!(mano.input_names()[3], "index_mcp_x");
        // calibrated on a 1.2x open hand, a 1.2x frame inverts as well
        let mut cal = KeypointsSource::new(
            &h,
            &KeypointsParams {
                calibration: Some(big(&open)),
                ..Default::default()
            },
        )
        .unwrap();
        cal.decode(&big(&lm), &mut z, &mut q2).unwrap();
        assert!(rms_deg(&q2, &truth) < 0.5);
        // projected onto 5 Santello synergies: the posture is the projection of the IK's
        let mut proj = KeypointsSource::new(
            &h,
            &KeypointsParams {
                synergies: Some(5),
                ..Default::default()
            },
        )
        .unwrap();
        let mut z5 = vec![0.0; 5];
        proj.decode(&flat_mp, &mut z5, &mut q2).unwrap();
        let s = synhand_santello::santello_synergies()
            .unwrap()
            .truncated(5)
            .unwrap();
        let mut zz = vec![0.0; 5];
        s.encode(&q1, &mut zz).unwrap();
        assert!(zz.iter().zip(&z5).all(|(a, b)| (a - b).abs() < 1e-6));
    }

    #[test]
    fn a_prior_steadies_noisy_frames_of_a_still_hand() {
        let h = hand();
        let mut rng = Rng::new(9);
        let truth = posture(&mut rng);
        let jitter = |prior: f64, rng: &mut Rng| {
            let mut src = KeypointsSource::new(
                &h,
                &KeypointsParams {
                    prior,
                    ..Default::default()
                },
            )
            .unwrap();
            let clean = src.ik().model_landmarks(&truth).unwrap();
            let (mut z, mut q) = (vec![0.0; 20], vec![0.0; 20]);
            let mut prev: Option<Vec<f64>> = None;
            let mut sum = 0.0;
            for _ in 0..100 {
                let mut lm = clean;
                for p in lm.iter_mut() {
                    *p += Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 0.002;
                }
                src.decode(
                    &flat(&lm, &nalgebra::Isometry3::identity(), 1.0),
                    &mut z,
                    &mut q,
                )
                .unwrap();
                if let Some(p) = &prev {
                    sum += rms_deg(&q, p);
                }
                prev = Some(q.clone());
            }
            sum / 99.0
        };
        let free = jitter(0.0, &mut Rng::new(3));
        let held = jitter(1e-4, &mut Rng::new(3));
        assert!(
            held < 0.7 * free,
            "frame-to-frame RMS change {held} deg with the prior, {free} deg without"
        );
        let _ = &mut rng;
    }

    #[test]
    fn degenerate_frames_are_refused() {
        let h = hand();
        let mut src = KeypointsSource::new(&h, &KeypointsParams::default()).unwrap();
        let (mut z, mut q) = (vec![0.0; 20], vec![0.0; 20]);
        let same = vec![0.1; 63];
        let e = src.decode(&same, &mut z, &mut q).unwrap_err().to_string();
        assert!(e.contains("degenerate landmarks"), "{e}");
        let mut lm = src.ik().model_landmarks(&[0.3; 20]).unwrap();
        lm[7] = lm[6];
        let e = src
            .decode(
                &flat(&lm, &nalgebra::Isometry3::identity(), 1.0),
                &mut z,
                &mut q,
            )
            .unwrap_err()
            .to_string();
        assert!(e.contains("index_pip") && e.contains("index_dip"), "{e}");
        let bad = KeypointsParams {
            calibration: Some(vec![0.0; 10]),
            ..Default::default()
        };
        assert!(KeypointsSource::new(&h, &bad).is_err());
        let _ = Rotation3::<f64>::identity();
    }
}
