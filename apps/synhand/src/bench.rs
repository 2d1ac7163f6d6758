//! `synhand bench`: timings of the hot paths, printed with the machine they ran on.
//!
//! Each figure is the median (and the minimum) over 15 batches of the time per call, after a
//! warm-up. Build with `--release` for figures worth recording.

use nalgebra::Point3;
use serde::Serialize;
use std::hint::black_box;
use std::time::Instant;
use synhand_core::{Config, Error, HandKinematics, Pipeline, Registry, Section, SectionKind};

/// The paradigmatic → Allegro benchmark config.
pub const SANTELLO_ALLEGRO: &str = include_str!("../configs/santello-allegro.toml");
/// Virtual-sphere configs timed by the benchmark.
pub const VS_DLR: &str = include_str!("../configs/mapping/dlr-hit2-virtual-sphere.toml");
pub const VS_ALLEGRO: &str = include_str!("../configs/mapping/allegro-virtual-sphere.toml");
/// Every shipped hand's virtual-sphere config: (hand, file under apps/synhand/configs/mapping,
/// text). Issue 23 asks for the step on each.
pub const VS_EVERY_HAND: [(&str, &str, &str); 7] = [
    ("DLR/HIT II", "dlr-hit2-virtual-sphere.toml", VS_DLR),
    (
        "ModHa",
        "modular-virtual-sphere.toml",
        include_str!("../configs/mapping/modular-virtual-sphere.toml"),
    ),
    ("Allegro", "allegro-virtual-sphere.toml", VS_ALLEGRO),
    (
        "LEAP",
        "leap-virtual-sphere.toml",
        include_str!("../configs/mapping/leap-virtual-sphere.toml"),
    ),
    (
        "Shadow",
        "shadow-virtual-sphere.toml",
        include_str!("../configs/mapping/shadow-virtual-sphere.toml"),
    ),
    (
        "D'Claw",
        "dclaw-virtual-sphere.toml",
        include_str!("../configs/mapping/dclaw-virtual-sphere.toml"),
    ),
    (
        "Barrett",
        "barrett-virtual-sphere.toml",
        include_str!("../configs/mapping/barrett-virtual-sphere.toml"),
    ),
];
/// The shipped EMG-LTI model (identified from synthetic seed 1), streamed by the benchmark.
pub const EMG_LTI_MODEL: &str = include_str!("../configs/models/emg-lti-synthetic-seed1.json");

#[derive(Debug, Clone, Serialize)]
pub struct Figure {
    pub name: String,
    pub median_ns: f64,
    pub min_ns: f64,
    pub calls_per_batch: usize,
    /// The problem's sizes, so a figure can be compared with a peer's on the same problem
    /// (issue 23); absent where the name says them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub problem: Option<serde_json::Value>,
}

#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    pub machine: String,
    pub cores: usize,
    pub profile: &'static str,
    pub figures: Vec<Figure>,
}

fn time(name: &str, calls: usize, mut f: impl FnMut()) -> Figure {
    for _ in 0..calls / 10 + 1 {
        f();
    }
    let mut per = Vec::with_capacity(15);
    for _ in 0..15 {
        let t = Instant::now();
        for _ in 0..calls {
            f();
        }
        per.push(t.elapsed().as_secs_f64() * 1e9 / calls as f64);
    }
    per.sort_by(|a, b| a.partial_cmp(b).unwrap());
    Figure {
        name: name.into(),
        median_ns: per[per.len() / 2],
        min_ns: per[0],
        calls_per_batch: calls,
        problem: None,
    }
}

/// The CPU model, from /proc/cpuinfo.
pub fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string())
}

fn pipeline_figure(
    name: &str,
    config: &Config,
    registry: &Registry,
    calls: usize,
) -> Result<Figure, Error> {
    let mut p = Pipeline::from_config(config, registry)?;
    let nz = p.source().input_dim();
    let mut cmd = vec![0.0; p.target_hand().n_actuators()];
    let mut z = vec![0.0; nz];
    let mut k = 0u64;
    // check once that it runs
    p.step(&z, &mut cmd)?;
    Ok(time(name, calls, || {
        k += 1;
        // a slow oscillation, so velocity-level mappings see motion and stay in range
        z[0] = 0.1 * ((k % 2000) as f64 / 1000.0 - 1.0).abs();
        let _ = black_box(p.step(black_box(&z), &mut cmd));
    }))
}

fn fk_jacobian_figure(
    name: &str,
    hand: &dyn HandKinematics,
    calls: usize,
) -> Result<Figure, Error> {
    let n = hand.n_actuators();
    let np = hand.reference_points().len();
    let mut q: Vec<f64> = hand
        .actuators()
        .iter()
        .map(|a| 0.5 * (a.limits[0].max(-1.0) + a.limits[1].min(1.0)))
        .collect();
    let mut pts = vec![Point3::origin(); np];
    let mut j = faer::Mat::zeros(3 * np, n);
    hand.reference_positions(&q, &mut pts)?;
    hand.reference_jacobian(&q, j.as_mut())?;
    let mut k = 0u64;
    Ok(time(name, calls, || {
        k += 1;
        q[0] += if k.is_multiple_of(2) { 1e-6 } else { -1e-6 };
        let _ = black_box(hand.reference_kinematics(black_box(&q), &mut pts, j.as_mut()));
    }))
}

/// The landmark frames the keypoints figures are timed on: the paradigmatic hand opening (the
/// Santello mean's fingers straightened) to a fist and back, 10 s at 30 Hz (300 frames), seen
/// through a camera's frame, as 63 values per frame in MediaPipe's order (what
/// `synhand bench --keypoints-only --frames-out` writes, for timing other tools on them).
pub fn keypoint_frames(
    src: &mut synhand_keypoints::KeypointsSource,
) -> Result<Vec<Vec<f64>>, Error> {
    use synhand_core::nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
    let camera = Isometry3::from_parts(
        Translation3::new(0.05, -0.02, 0.45),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 2.2),
    );
    let n_frames = 300;
    let mut frames = Vec::with_capacity(n_frames);
    for i in 0..n_frames {
        // open (the Santello mean's fingers straightened) to a fist and back, 10 s at 30 Hz
        let s = 0.5 - 0.5 * (std::f64::consts::TAU * i as f64 / n_frames as f64).cos();
        let q: Vec<f64> = (0..20)
            .map(|j| match j % 4 {
                0 if j > 0 => 0.1 - 0.05 * (j / 4) as f64,
                _ if j < 4 => [-0.6, 1.2, -0.2, 0.3][j] + 0.3 * s,
                _ => 0.1 + 1.2 * s,
            })
            .collect();
        let lm = src.ik().model_landmarks(&q).map_err(Error::from)?;
        frames.push(
            lm.iter()
                .flat_map(|p| {
                    let x = camera * p;
                    [x.x, x.y, x.z]
                })
                .collect::<Vec<f64>>(),
        );
    }
    Ok(frames)
}

/// Hand keypoints: one frame of landmarks to the paradigmatic hand's joints, warm-started (a
/// hand moving at about 1 rad/s seen at 30 Hz, through a camera's frame), and the whole
/// teleoperation step onto Allegro through the virtual sphere.
fn keypoints_figures(registry: &Registry, quick: bool) -> Result<Vec<Figure>, Error> {
    use synhand_core::SynergySource;
    let para = registry.build_hand(&Section::named(SectionKind::Source, "paradigmatic"))?;
    let params = synhand_keypoints::KeypointsParams::default();
    let mut src = synhand_keypoints::KeypointsSource::new(&para, &params)?;
    let frames = keypoint_frames(&mut src)?;
    let n_frames = frames.len();
    let (mut z, mut q) = (vec![0.0; 20], vec![0.0; 20]);
    for f in &frames {
        src.decode(f, &mut z, &mut q)?;
    }
    let calls = if quick { 100 } else { 20_000 };
    let mut k = 0;
    let ik = time(
        "keypoints -> paradigmatic joints (21 landmarks, camera frame, DLS IK warm-started, 30 Hz frames)",
        calls,
        || {
            k = (k + 1) % n_frames;
            let _ = black_box(src.decode(black_box(&frames[k]), &mut z, &mut q));
        },
    );
    let c = Config::parse(
        include_str!("../configs/keypoints-allegro.toml"),
        "apps/synhand/configs/keypoints-allegro.toml",
    )?;
    let mut p = Pipeline::from_config(&c, registry)?;
    let mut cmd = vec![0.0; p.target_hand().n_actuators()];
    for f in &frames {
        p.step(f, &mut cmd)?;
    }
    let mut k = 0;
    let step = time(
        "pipeline step: keypoints -> paradigmatic (IK) -> virtual sphere -> Allegro",
        calls / 2,
        || {
            k = (k + 1) % n_frames;
            let _ = black_box(p.step(black_box(&frames[k]), &mut cmd));
        },
    );
    // vector retargeting onto Allegro, the mapping alone on the IK's postures, and the whole step
    let c = Config::parse(
        include_str!("../configs/keypoints-allegro-vector.toml"),
        "apps/synhand/configs/keypoints-allegro-vector.toml",
    )?;
    let mut pv = Pipeline::from_config(&c, registry)?;
    for f in &frames {
        pv.step(f, &mut cmd)?;
    }
    let postures: Vec<Vec<f64>> = frames
        .iter()
        .map(|f| src.decode(f, &mut z, &mut q).map(|_| q.clone()))
        .collect::<Result<_, _>>()?;
    let vp: synhand_virtual_sphere::VectorRetargetingParams = c.mapping.params()?;
    let mut vr =
        synhand_virtual_sphere::VectorRetargeting::new(para.clone(), pv.target_hand().clone(), vp)
            .map_err(|m| Error::io("apps/synhand/configs/keypoints-allegro-vector.toml", m))?;
    {
        use synhand_core::MappingStrategy;
        vr.reset(&postures[0], pv.initial_target())?;
    }
    let zero = vec![0.0; 20];
    let s_h = faer::Mat::<f64>::zeros(0, 0);
    let mut k = 0;
    let mapping = time(
        "vector retargeting -> Allegro (4 pairs, 7 vectors, 3 Gauss-Newton steps), one frame",
        calls,
        || {
            use synhand_core::MappingStrategy;
            k = (k + 1) % n_frames;
            let m = synhand_core::SourceMotion {
                posture: &postures[k],
                velocity: &zero,
                z: &postures[k],
                z_velocity: &zero,
                synergy_matrix: s_h.as_ref(),
                dt: 1.0 / 30.0,
            };
            let _ = black_box(vr.map(black_box(&m), &mut cmd));
        },
    );
    let mut k = 0;
    let vstep = time(
        "pipeline step: keypoints -> paradigmatic (IK) -> vector retargeting -> Allegro",
        calls / 2,
        || {
            k = (k + 1) % n_frames;
            let _ = black_box(pv.step(black_box(&frames[k]), &mut cmd));
        },
    );
    Ok(vec![ik, step, mapping, vstep])
}

/// GPLVM figures: decode per call, and the fit time per iteration at ≥ 1000 rows (18 postures
/// with 7 interpolants per pair: 1089 rows). The full 500-iteration fit on 477 rows is timed by
/// `synhand bench --gplvm-fit` (it takes tens of seconds).
fn gplvm_figures(quick: bool) -> Result<Vec<Figure>, Error> {
    use synhand_core::{AngleUnit, PostureSet, SynergySource};
    let hand = synhand_hand_xu_prosthetic::xu_prosthetic_hand()?;
    let set = PostureSet::parse(
        synhand_hand_xu_prosthetic::XU2015_TABLE1,
        std::path::Path::new("xu2015"),
        AngleUnit::Deg,
        &hand,
    )?;
    let opts = synhand_gplvm::FitOptions {
        iterations: 100,
        ..Default::default()
    };
    let model = synhand_gplvm::fit(&set, &hand, opts, None)?;
    let mut src = synhand_gplvm::GplvmSource::new(model, &hand)?;
    let mut q = vec![0.0; 13];
    let mut z = [0.0; 2];
    let mut k = 0u64;
    let mut out = vec![time(
        "GPLVM decode (18 postures, latent dim 2)",
        if quick { 200 } else { 100_000 },
        || {
            k += 1;
            let x = [0.01 * (k % 100) as f64, -0.3];
            let _ = black_box(src.decode(black_box(&x), &mut z, &mut q));
        },
    )];
    if !quick {
        // Issue 23: whole fits at 117, 330, 477 and 1,089 rows (the three sets with 3
        // interpolants per pair, all 18 postures with 7), each beside a faer GEMM and a Cholesky
        // factor + inverse of the same size timed in the same run.
        for (sets, interpolants) in [
            (vec![1], 3),
            (vec![1, 2], 3),
            (vec![1, 2, 3], 3),
            (vec![1, 2, 3], 7),
        ] {
            out.push(gplvm_fit_figure(&set, &hand, &sets, interpolants)?);
        }
    }
    Ok(out)
}

/// CPU seconds this process has used (user + system, every thread).
fn cpu_seconds() -> f64 {
    // SAFETY: getrusage writes the struct it is given.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) };
    let t = |v: libc::timeval| v.tv_sec as f64 + v.tv_usec as f64 * 1e-6;
    t(u.ru_utime) + t(u.ru_stime)
}

/// Gflop/s of `f`, which performs `flops` floating-point operations, at its fastest of `runs`.
fn gflops(flops: f64, runs: usize, mut f: impl FnMut()) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..runs {
        let t = Instant::now();
        f();
        best = best.min(t.elapsed().as_secs_f64());
    }
    flops / best * 1e-9
}

/// One BC-GPLVM fit of 500 iterations on `sets` of the Xu table with `interpolants` per pair:
/// wall and CPU time, time per iteration against N³, ξ over the original postures, and the
/// fit's flop rate beside a faer GEMM (N × N × N) and a Cholesky factor + inverse of the same N.
fn gplvm_fit_figure(
    table: &synhand_core::PostureSet,
    hand: &synhand_core::KinematicTree,
    sets: &[i64],
    interpolants: usize,
) -> Result<Figure, Error> {
    use faer::linalg::cholesky::llt;
    let set = table.select_sets(sets)?;
    let opts = synhand_gplvm::FitOptions {
        iterations: 500,
        interpolants,
        ..Default::default()
    };
    let (cpu0, t) = (cpu_seconds(), Instant::now());
    let m = synhand_gplvm::fit(&set, hand, opts, None)?;
    let (wall, cpu) = (t.elapsed().as_secs_f64(), cpu_seconds() - cpu0);
    let (n, d, q) = (m.postures.len(), m.mean.len(), m.options.latent_dim);
    let (iterations, evaluations) = (m.iterations_run, m.evaluations);
    let mut src = synhand_gplvm::GplvmSource::new(m, hand)?;
    let xi = synhand_core::reconstruct(&mut src, &set, None)?.xi_deg;
    let nf = n as f64;
    // One evaluation: Cholesky N³/3, the triangular inverse N³/3, L⁻ᵀL⁻¹ (lower) N³/3, the solve
    // for α 2N²D, α αᵀ (lower) N²D, X = K_bc A and ∂/∂A = K_bc ∂/∂X 4N²q.
    let dense = nf.powi(3);
    let per_eval = dense + 3.0 * nf * nf * d as f64 + 4.0 * nf * nf * q as f64;
    let fit_gflops = per_eval * evaluations as f64 / wall * 1e-9;
    let a = faer::Mat::<f64>::from_fn(n, n, |i, j| ((i * 7 + j * 13) % 17) as f64 / 17.0 - 0.5);
    let mut c = faer::Mat::<f64>::zeros(n, n);
    let gemm = gflops(2.0 * dense, 5, || {
        faer::linalg::matmul::matmul(
            c.as_mut(),
            faer::Accum::Replace,
            a.as_ref(),
            a.as_ref(),
            1.0,
            faer::Par::Seq,
        )
    });
    let spd = faer::Mat::<f64>::from_fn(n, n, |i, j| {
        let t = i as f64 - j as f64;
        (-t * t / 200.0).exp() + if i == j { 1.0 } else { 0.0 }
    });
    let req = faer::dyn_stack::StackReq::any_of(&[
        llt::factor::cholesky_in_place_scratch::<f64>(n, faer::Par::Seq, Default::default()),
        llt::inverse::inverse_scratch::<f64>(n, faer::Par::Seq),
    ]);
    let mut buf = faer::dyn_stack::MemBuffer::new(req);
    let (mut l, mut inv) = (spd.clone(), faer::Mat::<f64>::zeros(n, n));
    let chol_inv = gflops(dense, 5, || {
        l.copy_from(&spd);
        let stack = faer::dyn_stack::MemStack::new(&mut buf);
        let _ = llt::factor::cholesky_in_place(
            l.as_mut(),
            Default::default(),
            faer::Par::Seq,
            stack,
            Default::default(),
        );
        llt::inverse::inverse(inv.as_mut(), l.as_ref(), faer::Par::Seq, stack);
    });
    let per_it = wall * 1e9 / iterations.max(1) as f64;
    Ok(Figure {
        name: format!(
            "GPLVM fit, {n} rows ({} postures, {interpolants} interpolants per pair), {iterations} iterations",
            set.len()
        ),
        median_ns: wall * 1e9,
        min_ns: wall * 1e9,
        calls_per_batch: 1,
        problem: Some(serde_json::json!({
            "rows": n,
            "postures": set.len(),
            "interpolants": interpolants,
            "dims": d,
            "latent_dim": q,
            "iterations": iterations,
            "evaluations": evaluations,
            "wall_s": wall,
            "cpu_s": cpu,
            "per_iteration_ms": per_it * 1e-6,
            "per_iteration_over_n3_ns": per_it / dense,
            "xi_deg": xi,
            "fit_gflops": fit_gflops,
            "gemm_gflops": gemm,
            "cholesky_inverse_gflops": chol_inv,
            "fit_fraction_of_gemm": fit_gflops / gemm,
            "cholesky_inverse_fraction_of_gemm": chol_inv / gemm,
        })),
    })
}

/// The runtime in one process (no wake-ups, no second process): publishing one input, and one
/// node cycle that receives it, steps the demo pipeline and publishes the command and posture.
fn runtime_figures(quick: bool) -> Result<Vec<Figure>, Error> {
    use synhand_runtime::node::RuntimeNode;
    use synhand_runtime::send::Sender;
    let text = format!(
        "{}\n[runtime]\nprefix = \"bench{}\"\nwait = \"busy-poll\"\n",
        crate::demo::DEMO_CONFIG,
        std::process::id()
    );
    let cfg = Config::parse(&text, crate::demo::DEMO_CONFIG_PATH)?;
    let rt = |e: synhand_runtime::RuntimeError| Error::io("synhand bench (runtime)", e);
    let mut node = RuntimeNode::configure(&cfg, &crate::registry(), true).map_err(rt)?;
    node.activate().map_err(rt)?;
    let mut sender = Sender::connect(&cfg, std::time::Duration::from_secs(5)).map_err(rt)?;
    let never = || false;
    let calls = if quick { 200 } else { 20_000 };
    let mut k = 0u64;
    let send = time(
        "runtime: publish one input + one node cycle, same process",
        calls,
        || {
            k += 1;
            let z = [0.001 * (k % 1000) as f64, 0.0];
            let _ = black_box(sender.send(&z));
            // keep the node's buffer drained so that this times publishing alone
            let _ = node.cycle(&never);
        },
    );
    let mut k = 0u64;
    let mut cycle_ns = Vec::with_capacity(calls);
    for _ in 0..calls {
        k += 1;
        let z = [0.001 * (k % 1000) as f64, 0.0];
        let _ = sender.send(&z);
        let t = Instant::now();
        let _ = black_box(node.cycle(&never));
        cycle_ns.push(t.elapsed().as_nanos() as f64);
    }
    cycle_ns.sort_by(|a, b| a.total_cmp(b));
    let cycle = Figure {
        name: "runtime: one node cycle (receive, check, Xu PCA -> Allegro step, publish command + posture)".into(),
        median_ns: cycle_ns[cycle_ns.len() / 2],
        min_ns: cycle_ns[0],
        calls_per_batch: 1,
        problem: None,
    };
    let _ = node.shutdown();
    Ok(vec![send, cycle])
}

/// Issue 7's figures: identification of Eq. 5 (order 8, 5 inputs, 5 outputs, 20 000 samples at
/// 100 Hz: PO-MOESP then 20 prediction-error iterations), the full identification with order
/// selection over 1..=12 (the 30-trial record), pole placement with `G`, and one streaming step.
fn emg_figures(quick: bool) -> Result<Vec<Figure>, Error> {
    use synhand_core::SynergySource;
    use synhand_emg_lti::{control, identify, pem, subspace, synthetic};
    let e = |m: String| Error::io("synhand bench (emg-lti)", m);
    let samples = if quick { 2_000 } else { 20_000 };
    let trials = (samples as f64 / (synthetic::TRIAL_S * synthetic::MODEL_HZ)).ceil() as usize + 1;
    let rec = synthetic::recording(8, trials, 7);
    let (xi, _) = synthetic::emg_synergies(&rec.emg, None);
    let (sigma, _) = synthetic::kinematic_synergies(&rec.glove, xi.nrows(), None);
    let (u, y) = (
        xi.rows(0, samples).into_owned(),
        sigma.rows(0, samples).into_owned(),
    );
    let pem_iterations = if quick { 3 } else { 20 };
    let t = Instant::now();
    let proj =
        subspace::Projection::new(&u, &y, identify::BLOCK_ROWS).map_err(|m| e(m.to_string()))?;
    let (m0, x0) = subspace::moesp(&proj, 8, &u, &y, 1.0 / synthetic::MODEL_HZ)
        .map_err(|m| e(m.to_string()))?;
    let t_sub = t.elapsed().as_secs_f64() * 1e9;
    let (model, _, rep) = pem::refine(&m0, &x0, &u, &y, pem_iterations);
    let t_all = t.elapsed().as_secs_f64() * 1e9;
    let mut out = vec![
        Figure {
            name: format!("emg-lti identification, order 8, 5 in / 5 out, {samples} samples: PO-MOESP ({} block rows)", identify::BLOCK_ROWS),
            median_ns: t_sub,
            min_ns: t_sub,
            calls_per_batch: 1,
            problem: Some(serde_json::json!({"samples": samples, "order": 8, "inputs": 5, "outputs": 5, "block_rows": identify::BLOCK_ROWS})),
        },
        Figure {
            name: format!(
                "emg-lti identification, order 8, 5 in / 5 out, {samples} samples: PO-MOESP + prediction error ({} LM iterations)",
                rep.iterations
            ),
            median_ns: t_all,
            min_ns: t_all,
            calls_per_batch: 1,
            problem: Some(serde_json::json!({"samples": samples, "order": 8, "inputs": 5, "outputs": 5, "block_rows": identify::BLOCK_ROWS, "lm_iterations": rep.iterations})),
        },
    ];
    if !quick {
        let rec = synthetic::recording(8, 30, 1);
        let (xi, _) = synthetic::emg_synergies(&rec.emg, None);
        let (sigma, _) = synthetic::kinematic_synergies(&rec.glove, xi.nrows(), None);
        let n = xi.nrows().min(sigma.nrows());
        let xi = xi.rows(0, n).into_owned();
        let t = Instant::now();
        let id = identify::identify(&xi, &sigma, 30, 1.0 / synthetic::MODEL_HZ, 12, 20)
            .map_err(|m| e(m.to_string()))?;
        let ns = t.elapsed().as_secs_f64() * 1e9;
        out.push(Figure {
            name: format!(
                "emg-lti identification with order selection 1..=12 (30 trials, {n} samples; chose {})",
                id.order
            ),
            median_ns: ns,
            min_ns: ns,
            calls_per_batch: 1,
            problem: Some(serde_json::json!({"samples": n, "trials": 30, "orders": [1, 12], "inputs": 5, "outputs": 5})),
        });
    }
    if !quick {
        // Issue 23's scaling: the subspace step (Gram matrix, Cholesky, B and x0) against the
        // record's length.
        let rec = synthetic::recording(8, 4 * trials, 7);
        let (xi, _) = synthetic::emg_synergies(&rec.emg, None);
        let (sigma, _) = synthetic::kinematic_synergies(&rec.glove, xi.nrows(), None);
        for n in [5_000, 10_000, 20_000, 40_000]
            .into_iter()
            .filter(|&n| n <= xi.nrows())
        {
            let (u, y) = (xi.rows(0, n).into_owned(), sigma.rows(0, n).into_owned());
            let mut f = time(
                &format!("emg-lti identification, PO-MOESP only, order 8, {n} samples (scaling)"),
                3,
                || {
                    let p = subspace::Projection::new(&u, &y, identify::BLOCK_ROWS);
                    if let Ok(p) = p {
                        let _ =
                            black_box(subspace::moesp(&p, 8, &u, &y, 1.0 / synthetic::MODEL_HZ));
                    }
                },
            );
            f.problem = Some(
                serde_json::json!({"samples": n, "order": 8, "inputs": 5, "outputs": 5, "block_rows": identify::BLOCK_ROWS}),
            );
            out.push(f);
        }
    }
    let (ac, bc) =
        control::to_continuous(&model.a, &model.b, model.dt).map_err(|m| e(m.to_string()))?;
    let poles = control::default_poles(8);
    let calls = if quick { 5 } else { 2_000 };
    let mut f = time(
        "emg-lti continuous-time conversion (d2c: log of [A B; 0 I] on its 8 state rows)",
        calls,
        || {
            let _ = black_box(control::to_continuous(
                black_box(&model.a),
                &model.b,
                model.dt,
            ));
        },
    );
    f.problem = Some(serde_json::json!({"order": 8, "inputs": 5}));
    out.push(f);
    out.push(time(
        "emg-lti pole placement (order 8, 5 inputs) + G = -[C(A-BK)^-1 B]^-1",
        calls,
        || {
            let k = control::place(black_box(&ac), &bc, &poles);
            if let Ok(k) = k {
                let _ = black_box(control::output_gain(&ac, &bc, &model.c, &k));
            }
        },
    ));
    let mut f = time(
        "emg-lti controller design: d2c + pole placement + G (order 8, 5 inputs)",
        calls,
        || {
            let _ = black_box(control::Controller::design(black_box(&model), &poles));
        },
    );
    f.problem = Some(serde_json::json!({"order": 8, "inputs": 5, "outputs": 5}));
    out.push(f);
    let shipped: synhand_emg_lti::EmgLtiModel =
        serde_json::from_str(EMG_LTI_MODEL).map_err(|m| e(m.to_string()))?;
    let mut src = synhand_emg_lti::EmgLtiSource::new(shipped).map_err(e)?;
    let rec = synthetic::recording(8, 5, 1);
    let (mut z, mut q) = (vec![0.0; 5], vec![0.0; 22]);
    let mut k = 0usize;
    let rows: Vec<[f64; 8]> = (0..rec.emg.nrows())
        .map(|r| std::array::from_fn(|c| rec.emg[(r, c)]))
        .collect();
    out.push(time(
        "emg-lti streaming step (8 raw EMG channels: band-pass, rectify, 8 Hz envelope, FIR; model step every 10th)",
        if quick { 200 } else { 100_000 },
        || {
            k = (k + 1) % rows.len();
            let _ = black_box(src.decode(black_box(&rows[k]), &mut z, &mut q));
        },
    ));
    Ok(out)
}

fn grasp_net_figures(registry: &Registry, quick: bool) -> Result<Vec<Figure>, Error> {
    use synhand_core::SynergySource;
    use synhand_grasp_net::{generator::Generator, model, objects, train};
    let e = |m: String| Error::io("synhand bench (grasp-net)", m);
    let m = crate::grasp_net::load_model(None)?;
    let hand = registry.build_hand(&Section::named(SectionKind::Source, "dexmart"))?;
    let mut out = Vec::new();
    let mut src = synhand_grasp_net::GraspNetSource::new(m.clone()).map_err(e)?;
    let (mut z, mut q) = (vec![0.0; 3], vec![0.0; 15]);
    let mut k = 0usize;
    out.push(time(
        "grasp-net decode (min-max, 3-5-3 tanh net, c = c_bar + E alpha; 15 joints)",
        if quick { 200 } else { 100_000 },
        || {
            k += 1;
            let f = [0.03 + 0.00005 * (k % 1000) as f64, 0.2, (k % 2) as f64];
            let _ = black_box(src.decode(black_box(&f), &mut z, &mut q));
        },
    ));
    let g = Generator::new(hand.as_ref()).map_err(e)?;
    let spec = objects::held_out_set()[6];
    out.push(time(
        "grasp generation: one closing of the DEXMART-like hand on a 7.6 cm cylinder (400 samples, link-wise contact stop)",
        if quick { 1 } else { 20 },
        || {
            let _ = black_box(g.generate(black_box(&spec)));
        },
    ));
    let grasps = model::generate(hand.as_ref(), &objects::training_set()).map_err(e)?;
    let x: Vec<[f64; 3]> = grasps.iter().map(|g| g.spec.features()).collect();
    let y: Vec<[f64; 3]> = grasps.iter().map(|g| m.alpha(&g.posture)).collect();
    let settings = train::TrainSettings::default();
    out.push(time(
        "grasp-net training: Levenberg-Marquardt, 48 patterns (34 train), early stopping, seed 1",
        if quick { 1 } else { 20 },
        || {
            let _ = black_box(train::train(black_box(&x), &y, &settings));
        },
    ));
    Ok(out)
}

/// Grasp analysis on the paradigmatic hand at the Santello mean holding a cube at its five
/// fingertips (the §4.1 grasp; hard fingers, 8-edge cones, its 20 joints as references, 1 N·m
/// effort limits).
fn grasp_figures(registry: &Registry, quick: bool) -> Result<Vec<Figure>, Error> {
    use synhand_core::grasp::{GraspSettings, ObjectProperties, PerActuator};
    let e = |m: synhand_grasp::GraspError| Error::io("synhand bench (grasp)", m.to_string());
    // The paradigmatic hand at the Santello mean (the §4.1 grasp).
    let c = Config::parse(
        VS_DLR,
        "apps/synhand/configs/mapping/dlr-hit2-virtual-sphere.toml",
    )?;
    let mut pipe = Pipeline::from_config(&c, registry)?;
    let mut cmd = vec![0.0; pipe.target_hand().n_actuators()];
    pipe.step(&vec![0.0; pipe.source().input_dim()], &mut cmd)?;
    let hand = pipe.source_hand().clone();
    let na = hand.n_actuators();
    let q = pipe.source_posture().to_vec();
    let (contacts, centre) = crate::grasp::fingertip_contacts(hand.as_ref(), &q)?;
    let settings = GraspSettings {
        effort: Some(PerActuator::All(1.0)),
        ..Default::default()
    };
    let props = ObjectProperties {
        mass: Some(0.2),
        ..Default::default()
    };
    let grasp = synhand_grasp::Grasp {
        hand: hand.as_ref(),
        q: q.clone(),
        contacts: contacts.clone(),
        centre,
        synergies: faer::Mat::identity(na, na),
        synergy_names: vec![],
    };
    let mut out = Vec::new();
    let opts = synhand_grasp::Options::default();
    out.push(time(
        "grasp analysis: 5 hard-finger contacts on the paradigmatic hand (G, J, ranks, force closure and L1 epsilon with 8-edge cones, the quasi-static maps)",
        if quick { 2 } else { 200 },
        || {
            let _ = black_box(synhand_grasp::analyze(black_box(&grasp), &settings, &props, &opts));
        },
    ));
    let cones = synhand_grasp::quality::ConeSettings {
        friction: 0.5,
        edges: 8,
        torsional_friction: 0.005,
        torque_scale: synhand_grasp::quality::default_torque_scale(&contacts, &centre),
    };
    out.push(time(
        "grasp quality alone: force closure and L1 epsilon, 5 contacts x 8 edges (inner polytope, 6-D)",
        if quick { 2 } else { 200 },
        || {
            let w = synhand_grasp::quality::primitive_wrenches(&contacts, &centre, &cones);
            let _ = black_box(synhand_grasp::quality::epsilon_l1(black_box(&w)));
        },
    ));
    out.push(time(
        "grasp quality: L-inf epsilon, 5 contacts x 8 edges (inner polytope on the Minkowski sum's support function)",
        if quick { 2 } else { 200 },
        || {
            let w = synhand_grasp::quality::primitive_wrenches(&contacts, &centre, &cones);
            let _ = black_box(synhand_grasp::quality::epsilon_linf(black_box(&w)));
        },
    ));
    let g = synhand_grasp::matrices::grasp_matrix(&contacts, &centre);
    let j = synhand_grasp::matrices::hand_jacobian(hand.as_ref(), &q, &contacts).map_err(e)?;
    let qs = synhand_grasp::QuasiStatic::new(
        g.as_ref(),
        j.as_ref(),
        faer::Mat::<f64>::identity(na, na).as_ref(),
        synhand_grasp::Stiffness {
            contact: synhand_grasp::quasistatic::contact_stiffness(&contacts, 1000.0, 0.01),
            joint: vec![2.0; na],
            synergy: None,
        },
    )
    .map_err(e)?;
    let dz = vec![0.01; na];
    let gap = vec![0.0; g.ncols()];
    out.push(time(
        "quasi-static solve: one reference change and wrench (5 contacts, 20 joints; maps precomputed)",
        if quick { 20 } else { 20_000 },
        || {
            let _ = black_box(qs.solve(black_box(&dz), &[0.1, 0.0, -1.0, 0.0, 0.0, 0.0], &gap));
        },
    ));
    let problem = synhand_grasp::SqueezeProblem {
        wrenches: synhand_grasp::squeeze::weight_wrenches(0.2, 9.81, 2.0),
        friction: 0.5,
        friction_margin: 0.2,
        min_normal_force: 0.05,
        torsional_friction: 0.005,
        efforts: vec![Some(1.0); na],
        posture: q.clone(),
        limits: hand.actuators().iter().map(|a| a.limits).collect(),
    };
    out.push(time(
        "squeeze: 5 contacts, 6 external wrenches, 20 joint references, exact friction cones, effort limits (Clarabel SOCP)",
        if quick { 2 } else { 200 },
        || {
            let _ = black_box(synhand_grasp::squeeze::squeeze(
                &qs, &contacts, &gap, &problem,
            ));
        },
    ));
    Ok(out)
}

/// Runs the grasp-analysis benchmarks alone.
/// Only the hand-keypoints figures (`synhand bench --keypoints-only`).
pub fn run_keypoints(registry: &Registry, quick: bool) -> Result<BenchReport, Error> {
    Ok(report(keypoints_figures(registry, quick)?))
}

pub fn run_grasp(registry: &Registry, quick: bool) -> Result<BenchReport, Error> {
    Ok(report(grasp_figures(registry, quick)?))
}

/// The figures with the machine they were measured on.
fn report(figures: Vec<Figure>) -> BenchReport {
    BenchReport {
        machine: cpu_model(),
        cores: std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1),
        profile: if cfg!(debug_assertions) {
            "debug"
        } else {
            "release"
        },
        figures,
    }
}

/// The limit-constrained encode (Xu et al., Eq. 19) of one posture: the Xu hand's PCA, k = 2,
/// 13 actuators (26 limit rows), of a posture at every actuator's upper limit (constraints
/// active at the answer).
fn constrained_encode_figure(
    demo: &Config,
    registry: &Registry,
    calls: usize,
) -> Result<Figure, Error> {
    let p = synhand_core::Pipeline::from_config(demo, registry)?;
    let src = p.source();
    let limits: Vec<[f64; 2]> = p
        .source_hand()
        .actuators()
        .iter()
        .map(|a| a.limits)
        .collect();
    let q: Vec<f64> = limits.iter().map(|l| l[1]).collect();
    let mut z = vec![0.0; src.synergy_dim()];
    src.encode_within_limits(&q, &limits, &mut z)?;
    Ok(time(
        &format!(
            "limit-constrained encode (Xu Eq. 19): Xu hand PCA k={}, {} actuators, one posture",
            src.synergy_dim(),
            limits.len()
        ),
        calls,
        || {
            let _ = src.encode_within_limits(black_box(&q), &limits, &mut z);
        },
    ))
}

/// Runs every benchmark.
pub fn run(registry: &Registry, quick: bool) -> Result<BenchReport, Error> {
    let calls = if quick { 200 } else { 100_000 };
    let mut figures = mapping_figures(registry, calls)?;
    figures.extend(gplvm_figures(quick)?);
    figures.extend(emg_figures(quick)?);
    figures.extend(grasp_net_figures(registry, quick)?);
    figures.extend(grasp_figures(registry, quick)?);
    figures.extend(runtime_figures(quick)?);
    figures.extend(keypoints_figures(registry, quick)?);
    let para = registry.build_hand(&Section::named(SectionKind::Source, "paradigmatic"))?;
    figures.push(fk_jacobian_figure(
        "FK + Jacobian, 20-DoF paradigmatic hand (5 points, 15x20)",
        para.as_ref(),
        calls,
    )?);
    let allegro = registry.build_hand(&Section::named(SectionKind::Source, "allegro"))?;
    figures.push(fk_jacobian_figure(
        "FK + Jacobian, Allegro URDF (4 points, 12x16)",
        allegro.as_ref(),
        calls,
    )?);
    Ok(report(figures))
}

/// The GPLVM figures alone (`synhand bench --gplvm-only`).
pub fn run_gplvm(quick: bool) -> Result<BenchReport, Error> {
    Ok(report(gplvm_figures(quick)?))
}

/// The EMG-LTI figures alone (`synhand bench --emg-only`).
pub fn run_emg(quick: bool) -> Result<BenchReport, Error> {
    Ok(report(emg_figures(quick)?))
}

/// The mapping figures alone (`synhand bench --mapping-only`): the linear pipeline steps, the
/// Eq. 19 encode and the virtual-sphere step on every shipped hand.
pub fn run_mapping(registry: &Registry, quick: bool) -> Result<BenchReport, Error> {
    let calls = if quick { 200 } else { 100_000 };
    Ok(report(mapping_figures(registry, calls)?))
}

fn mapping_figures(registry: &Registry, calls: usize) -> Result<Vec<Figure>, Error> {
    let mut figures = Vec::new();
    let santello = Config::parse(
        SANTELLO_ALLEGRO,
        "apps/synhand/configs/santello-allegro.toml",
    )?;
    figures.push(pipeline_figure(
        "pipeline step: paradigmatic hand, linear synergy decode (k=2) + joint-to-joint -> Allegro",
        &santello,
        registry,
        calls,
    )?);
    let demo = Config::parse(crate::demo::DEMO_CONFIG, crate::demo::DEMO_CONFIG_PATH)?;
    figures.push(pipeline_figure(
        "pipeline step: Xu hand, PCA decode (k=2) + joint-to-joint -> Allegro",
        &demo,
        registry,
        calls,
    )?);
    figures.push(constrained_encode_figure(&demo, registry, calls)?);
    for (hand, file, text) in VS_EVERY_HAND {
        let c = Config::parse(text, &format!("apps/synhand/configs/mapping/{file}"))?;
        let p = Pipeline::from_config(&c, registry)?;
        let problem = serde_json::json!({
            "synergies": p.source().input_dim(),
            "source_actuators": p.source_hand().n_actuators(),
            "source_points": p.source_hand().reference_points().len(),
            "target_actuators": p.target_hand().n_actuators(),
            "target_points": p.target_hand().reference_points().len(),
        });
        let name = format!(
            "virtual-sphere step (FK, Jacobians, spheres, pseudo-inverses, q_r update): paradigmatic (Santello k={}) -> {hand} ({} actuators, {} points)",
            p.source().input_dim(),
            p.target_hand().n_actuators(),
            p.target_hand().reference_points().len()
        );
        let mut f = pipeline_figure(&name, &c, registry, calls / 10)?;
        f.problem = Some(problem);
        figures.push(f);
    }
    Ok(figures)
}
