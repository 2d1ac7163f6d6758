//! # synhand-grasp
//!
//! Grasps judged by mechanics, not only by posture (SynGrasp's analysis; HANDS.DVI §4):
//!
//! - [`contacts`]: contact points, normals, links and models, from a contact-stopped closing
//!   or from a file;
//! - [`matrices`]: the grasp matrix `G` and the hand Jacobian `J`;
//! - [`quality`]: force closure, Ferrari–Canny ε (L1 and L∞), σ_min(G), isotropy, the
//!   manipulability ellipsoid of `J S`;
//! - [`polytope`]: ε from an inner polytope grown toward the nearest facet (Zheng 2013), with
//!   Qhull's whole hull as fallback and reference;
//! - [`quasistatic`]: the compliance model with soft synergies in closed form, the
//!   controllable internal forces, the contact energy (HANDS.DVI Eq. 19);
//! - [`squeeze`]: the least-effort squeeze that makes a contact posture hold an object against
//!   its weight in every direction, or the verdict that none exists;
//! - [`analyze`]: all of it for one grasp, as one report.
//!
//! SI units: metres, radians, newtons, N·m. Everything is in the hand's base frame; object
//! displacements are twists `[Δx, Δy, Δz, Δθx, Δθy, Δθz]` about the object centre.

pub mod contacts;
pub mod linalg;
pub mod matrices;
pub mod polytope;
pub mod quality;
pub mod quasistatic;
pub mod squeeze;

use faer::Mat;
use nalgebra::Point3;
use serde::Serialize;
use synhand_core::grasp::{GraspSettings, ObjectProperties};
use synhand_core::{HandError, HandKinematics};

pub use contacts::{Contact, ContactFile};
pub use quasistatic::{QuasiStatic, Response, Stiffness};
pub use squeeze::{Squeeze, SqueezeProblem};

/// What went wrong in an analysis.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GraspError {
    /// A bad input, naming its field.
    #[error("field `{field}`: {message}")]
    Input { field: String, message: String },
    #[error(transparent)]
    Hand(#[from] HandError),
    /// The contacts leave the object a free motion.
    #[error("{0}")]
    Unrestrained(String),
    #[error("{0}")]
    Solver(String),
}

impl GraspError {
    pub fn input(field: impl Into<String>, message: impl Into<String>) -> Self {
        GraspError::Input {
            field: field.into(),
            message: message.into(),
        }
    }
}

/// One grasp to analyse: the hand at a posture, its contacts, the object centre and the
/// synergy matrix the hand is driven through.
pub struct Grasp<'a> {
    pub hand: &'a dyn HandKinematics,
    /// The contact posture (actuators).
    pub q: Vec<f64>,
    pub contacts: Vec<Contact>,
    pub centre: Point3<f64>,
    /// `S` (n_actuators × n_z): `S_h` of the source, the mapped `S_r`, or the identity for a
    /// joint-space squeeze.
    pub synergies: Mat<f64>,
    /// What the columns of `S` are (for reports).
    pub synergy_names: Vec<String>,
}

/// The per-actuator values the analysis needs, from `[grasp]` and the hand.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HandStiffness {
    pub joint_stiffness: Vec<f64>,
    pub efforts: Vec<Option<f64>>,
}

impl HandStiffness {
    /// `[grasp] joint_stiffness` per actuator, and the effort limits (`[grasp] effort`, else the
    /// hand's own).
    pub fn resolve(hand: &dyn HandKinematics, s: &GraspSettings) -> Result<Self, GraspError> {
        let names: Vec<&str> = hand.actuators().iter().map(|a| a.name.as_str()).collect();
        let k = s
            .joint_stiffness
            .resolve(&names)
            .map_err(|m| GraspError::input("grasp.joint_stiffness", m))?;
        let joint_stiffness = k
            .iter()
            .zip(&names)
            .map(|(v, n)| {
                v.ok_or_else(|| {
                    GraspError::input(
                        "grasp.joint_stiffness",
                        format!("no stiffness for actuator `{n}`: give a `default`"),
                    )
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let given = match &s.effort {
            Some(e) => e
                .resolve(&names)
                .map_err(|m| GraspError::input("grasp.effort", m))?,
            None => vec![None; names.len()],
        };
        let efforts = given
            .iter()
            .zip(hand.actuators())
            .map(|(g, a)| g.or(a.effort))
            .collect();
        Ok(Self {
            joint_stiffness,
            efforts,
        })
    }
}

/// What to compute beyond the matrices and quality.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Options {
    /// A synergy reference change to report the quasi-static response to.
    pub dz_r: Option<Vec<f64>>,
    /// An external wrench on the object for the same response.
    pub wrench: Option<[f64; 6]>,
    /// Compute the squeeze for the object's weight (needs a mass).
    pub squeeze: bool,
    /// Compute ε for the L∞ grasp wrench space too (about 1 ms for 5 contacts).
    pub linf: bool,
    /// ε from Qhull's whole hull instead of the inner polytope: the same value (to 1e-9, as the
    /// tests check), 30–50× slower for L1, and for L∞ a Minkowski sum that takes seconds to
    /// minutes beyond 3 contacts.
    pub qhull: bool,
}

/// Ranks and subspaces.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Ranks {
    pub rank_g: usize,
    pub rank_j: usize,
    pub rank_js: usize,
    /// `dim ker G = n_l − rank G`.
    pub internal_forces: usize,
    /// The internal forces the synergies control, `rank E` (absent where the model has no
    /// solution).
    pub controllable_internal_forces: Option<usize>,
    /// Rigid-body motions the hand can impose through its synergies without deforming any
    /// contact (SynGrasp's `SGrbMotions`: the null space of `[J S, −Gᵀ]`): an orthonormal basis
    /// of the object twists `u` in it (`Gᵀ u = J S ż` for some `ż`). Synergy motions that move
    /// no contact (`J S ż = 0`, `u = 0`) are not counted.
    pub rigid_body_motions: Vec<[f64; 6]>,
}

/// The quality measures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Quality {
    pub force_closure: bool,
    pub epsilon_l1: quality::Epsilon,
    pub epsilon_linf: Option<quality::Epsilon>,
    pub sigma_min_g: f64,
    pub sigma_max_g: f64,
    /// `σ_min / σ_max` of `G`.
    pub isotropy: f64,
    pub js_ellipsoid: quality::Ellipsoid,
    pub cones: quality::ConeSettings,
}

/// One analysis.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Analysis {
    pub hand: String,
    pub posture: Vec<f64>,
    pub centre: [f64; 3],
    pub contacts: Vec<Contact>,
    pub synergies: Vec<String>,
    /// `G`, rows.
    pub g: Vec<Vec<f64>>,
    /// `J`, rows.
    pub j: Vec<Vec<f64>>,
    pub ranks: Ranks,
    pub quality: Quality,
    pub stiffness: HandStiffness,
    /// The contact stiffness, N/m.
    pub contact_stiffness: f64,
    /// Why the quasi-static model has no solution, when it has none.
    pub quasistatic_error: Option<String>,
    /// The response to [`Options::dz_r`] / [`Options::wrench`].
    pub response: Option<Response>,
    /// Per synergy, the contact energy a unit reference change on it stores (Eq. 19), J.
    pub synergy_energy: Vec<f64>,
    /// The object motion per unit reference of each synergy (`∂Δu/∂Δz_r`, columns).
    pub object_motion: Vec<[f64; 6]>,
    pub squeeze: Option<Squeeze>,
}

/// The gap vector of the quasi-static model: each contact's normal times its gap, on its force
/// components (frictionless: the gap itself).
pub fn gap_vector(contacts: &[Contact]) -> Vec<f64> {
    let mut g = vec![0.0; matrices::force_components(contacts)];
    for (c, r) in contacts.iter().zip(matrices::blocks(contacts)) {
        match c.model {
            synhand_core::grasp::ContactModel::Frictionless => g[r.start] = c.gap,
            _ => {
                for a in 0..3 {
                    g[r.start + a] = c.gap * c.normal[a];
                }
            }
        }
    }
    g
}

/// Analyses one grasp.
pub fn analyze(
    grasp: &Grasp<'_>,
    settings: &GraspSettings,
    object: &ObjectProperties,
    options: &Options,
) -> Result<Analysis, GraspError> {
    let hand = grasp.hand;
    if grasp.contacts.is_empty() {
        return Err(GraspError::input(
            "contacts",
            "no contacts: nothing to analyse",
        ));
    }
    let na = hand.n_actuators();
    if grasp.q.len() != na || grasp.q.iter().any(|v| !v.is_finite()) {
        return Err(GraspError::input(
            "posture",
            format!("expected {na} finite actuator values, found {:?}", grasp.q),
        ));
    }
    let s = grasp.synergies.as_ref();
    if s.nrows() != na {
        return Err(GraspError::Solver(format!(
            "the synergy matrix has {} rows, the hand {na} actuators",
            s.nrows()
        )));
    }
    let g = matrices::grasp_matrix(&grasp.contacts, &grasp.centre);
    let j = matrices::hand_jacobian(hand, &grasp.q, &grasp.contacts)?;
    let js = &j * s;
    let nz = s.ncols();
    let nl = g.ncols();
    // One SVD each of G and J S serves the ranks, σ(G), the ellipsoid and the rigid-body motions.
    let sigma_g = linalg::singular_values(g.as_ref());
    let rank_g = linalg::rank_of(6, nl, &sigma_g);
    let (sigma_js, u_js) = linalg::svd_left(js.as_ref());
    let rank_js = linalg::rank_of(nl, nz, &sigma_js);
    let identity_synergies =
        nz == na && (0..na).all(|r| (0..na).all(|c| s[(r, c)] == if r == c { 1.0 } else { 0.0 }));
    let rank_j = if identity_synergies {
        rank_js
    } else {
        linalg::rank(j.as_ref())
    };
    // Rigid-body motions: object twists u with Gᵀ u in the range of J S, i.e. the null space of
    // (I − U_r U_rᵀ) Gᵀ (U_r: the left singular vectors of J S within its rank).
    let rigid_body_motions: Vec<[f64; 6]> = {
        let ur = u_js.subcols(0, rank_js);
        let gt = g.transpose();
        let off_range = gt - ur * (ur.transpose() * gt);
        let basis = linalg::null_space(off_range.as_ref());
        (0..basis.ncols())
            .map(|k| std::array::from_fn(|i| basis[(i, k)]))
            .collect()
    };
    let friction = object.friction_or_default();
    let cones = quality::ConeSettings {
        friction,
        edges: settings.cone_edges,
        torsional_friction: settings.torsional_friction,
        torque_scale: settings
            .torque_scale
            .unwrap_or_else(|| quality::default_torque_scale(&grasp.contacts, &grasp.centre)),
    };
    let wrenches = quality::primitive_wrenches(&grasp.contacts, &grasp.centre, &cones);
    let epsilon_l1 = if options.qhull {
        quality::epsilon_l1_qhull(&wrenches)?
    } else {
        quality::epsilon_l1(&wrenches)?
    };
    // The origin lies strictly inside the L∞ space exactly when it does inside the L1 space
    // (both are force closure: the primitive wrenches positively span ℝ⁶), so without force
    // closure ε_L∞ is 0 too and is not computed.
    let epsilon_linf = if !options.linf {
        None
    } else if epsilon_l1.value <= 1e-9 {
        Some(quality::Epsilon {
            value: 0.0,
            ..epsilon_l1.clone()
        })
    } else if options.qhull {
        quality::epsilon_linf_qhull(&wrenches)?
    } else {
        quality::epsilon_linf(&wrenches)?
    };
    let (smin, smax) = quality::grasp_matrix_extremes(&sigma_g);
    let quality = Quality {
        force_closure: epsilon_l1.value > 1e-9,
        epsilon_l1,
        epsilon_linf,
        sigma_min_g: smin,
        sigma_max_g: smax,
        isotropy: if smax > 0.0 { smin / smax } else { 0.0 },
        js_ellipsoid: quality::ellipsoid_of(&sigma_js, u_js.as_ref(), rank_js),
        cones,
    };
    let stiffness = HandStiffness::resolve(hand, settings)?;
    let kc_value = object.stiffness_or_default();
    let kc =
        quasistatic::contact_stiffness(&grasp.contacts, kc_value, settings.torsional_stiffness);
    let gap = gap_vector(&grasp.contacts);
    let qs = QuasiStatic::new(
        g.as_ref(),
        j.as_ref(),
        s,
        Stiffness {
            contact: kc,
            joint: stiffness.joint_stiffness.clone(),
            synergy: settings.synergy_stiffness.map(|k| vec![k; nz]),
        },
    );
    let mut out = Analysis {
        hand: hand.name().to_string(),
        posture: grasp.q.clone(),
        centre: grasp.centre.coords.into(),
        contacts: grasp.contacts.clone(),
        synergies: grasp.synergy_names.clone(),
        g: linalg::rows(g.as_ref()),
        j: linalg::rows(j.as_ref()),
        ranks: Ranks {
            rank_g,
            rank_j,
            rank_js,
            internal_forces: nl - rank_g,
            controllable_internal_forces: None,
            rigid_body_motions,
        },
        quality,
        stiffness,
        contact_stiffness: kc_value,
        quasistatic_error: None,
        response: None,
        synergy_energy: vec![],
        object_motion: vec![],
        squeeze: None,
    };
    let qs = match qs {
        Ok(q) => q,
        Err(e @ GraspError::Unrestrained(_)) => {
            out.quasistatic_error = Some(e.to_string());
            if options.squeeze {
                out.squeeze = Some(Squeeze::refused(format!(
                    "{e}: this grasp cannot hold an object"
                )));
            }
            return Ok(out);
        }
        Err(e) => return Err(e),
    };
    out.ranks.controllable_internal_forces = Some(qs.controllable_internal_force_count());
    out.synergy_energy = qs.synergy_energies();
    let du = qs.object_motion_map();
    out.object_motion = (0..nz)
        .map(|k| std::array::from_fn(|i| du[(i, k)]))
        .collect();
    if options.dz_r.is_some() || options.wrench.is_some() {
        let dz = options.dz_r.clone().unwrap_or_else(|| vec![0.0; nz]);
        if dz.len() != nz || dz.iter().any(|v| !v.is_finite()) {
            return Err(GraspError::input(
                "dz",
                format!(
                    "expected {nz} finite synergy reference changes ({:?}), found {dz:?}",
                    grasp.synergy_names
                ),
            ));
        }
        let w = options.wrench.unwrap_or([0.0; 6]);
        if w.iter().any(|v| !v.is_finite()) {
            return Err(GraspError::input("wrench", "expected six finite numbers"));
        }
        out.response = Some(qs.solve(&dz, &w, &gap));
    }
    if options.squeeze {
        let mass = object.mass.ok_or_else(|| {
            GraspError::input("object.mass", "the squeeze needs the object's mass (kg)")
        })?;
        let problem = SqueezeProblem {
            wrenches: squeeze::weight_wrenches(mass, settings.gravity, settings.safety_factor),
            friction,
            friction_margin: settings.friction_margin,
            min_normal_force: settings.min_normal_force,
            torsional_friction: settings.torsional_friction,
            efforts: out.stiffness.efforts.clone(),
            posture: grasp.q.clone(),
            limits: hand.actuators().iter().map(|a| a.limits).collect(),
        };
        out.squeeze = Some(squeeze::squeeze(&qs, &grasp.contacts, &gap, &problem)?);
    }
    Ok(out)
}

/// The synergy matrix a squeeze on `pipe`'s target hand is commanded through, with its column
/// names and what they are (`"synergies"` or `"joints"`), at the pipeline's current synergy
/// coordinates: the mapped synergies `S_r = ∂q_r/∂z` where the mapping gives them
/// ([`synhand_core::Pipeline::target_synergy_matrix`]: `S_h` itself for `identity`, the
/// coupled rows of `S_h` for `joint-to-joint`, the sphere map's linearisation for the virtual
/// sphere), the target's joints (`S = I`) otherwise or when `through` asks for them. Rows of
/// actuators that `moves` marks false (the fingers out of contact) are zero: a squeeze moves
/// only the fingers that touch.
pub fn pipeline_synergies(
    pipe: &mut synhand_core::Pipeline,
    moves: &[bool],
    through: synhand_core::grasp::SqueezeSpace,
) -> Result<(Mat<f64>, Vec<String>, &'static str), GraspError> {
    let target = pipe.target_hand().clone();
    if through == synhand_core::grasp::SqueezeSpace::Synergies {
        let s_r = pipe
            .target_synergy_matrix()
            .map_err(|e| GraspError::Solver(format!("the synergy matrix: {e}")))?;
        if let Some(s) = s_r {
            let src = pipe.source();
            let nz = src.synergy_dim();
            let names = if src.input_dim() == nz
                && matches!(
                    src.input_kind(),
                    synhand_core::InputKind::SynergyCoordinates
                        | synhand_core::InputKind::GraspParameters
                ) {
                src.input_names().to_vec()
            } else {
                (1..=nz).map(|k| format!("z{k}")).collect()
            };
            return Ok((masked(s, moves), names, "synergies"));
        }
    }
    let (s, names) = joint_synergies(target.as_ref(), moves);
    Ok((s, names, "joints"))
}

/// `S` for a joint-space squeeze: one column per actuator that `moves` marks.
pub fn joint_synergies(hand: &dyn HandKinematics, moves: &[bool]) -> (Mat<f64>, Vec<String>) {
    let na = hand.n_actuators();
    let cols: Vec<usize> = (0..na).filter(|a| moves[*a]).collect();
    let s = Mat::from_fn(na, cols.len(), |r, c| if cols[c] == r { 1.0 } else { 0.0 });
    let names = cols
        .iter()
        .map(|&a| hand.actuators()[a].name.clone())
        .collect();
    (s, names)
}

/// The actuators of the fingers that have a contact (a finger's own actuators).
pub fn contact_actuators(
    hand: &dyn HandKinematics,
    q: &[f64],
    pieces: &[Vec<usize>],
) -> Result<Vec<bool>, GraspError> {
    let mut m = vec![false; hand.n_actuators()];
    for (f, chain) in hand.finger_chains(q)?.iter().enumerate() {
        if pieces.get(f).is_some_and(|p| !p.is_empty()) {
            for &a in &chain.actuators {
                m[a] = true;
            }
        }
    }
    Ok(m)
}

/// A short account of an analysis for reports: quality and the squeeze.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    pub contacts: usize,
    pub links: Vec<String>,
    pub force_closure: bool,
    pub epsilon_l1: f64,
    pub sigma_min_g: f64,
    pub isotropy: f64,
    /// `"synergies"` or `"joints"`: what the squeeze is commanded through.
    pub squeeze_space: String,
    pub squeeze: Option<SqueezeSummary>,
}

/// The squeeze, in short.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SqueezeSummary {
    pub holds: bool,
    pub reason: Option<String>,
    pub effort_ratio: Option<f64>,
    pub friction_margin: f64,
    /// The smallest and largest normal force over contacts and wrenches, N.
    pub normal_force: [f64; 2],
    /// The largest `‖G λ + w‖` over the wrenches.
    pub balance_residual: f64,
    pub dq_r: Vec<f64>,
    /// Actuators the commanded squeeze had to be clamped on (limits).
    pub clamped: usize,
    /// Per external wrench: the predicted contact forces (normal, tangential, friction use),
    /// the joint torques and the balance.
    pub cases: Vec<squeeze::WrenchCase>,
}

impl Summary {
    pub fn of(a: &Analysis, space: &str) -> Self {
        let squeeze = a.squeeze.as_ref().map(|s| {
            let res = s
                .cases
                .iter()
                .fold(0.0f64, |m, c| m.max(c.balance_residual));
            SqueezeSummary {
                holds: s.holds,
                reason: s.reason.clone(),
                effort_ratio: s.effort_ratio,
                friction_margin: s.friction_margin,
                normal_force: s.normal_force_range(),
                balance_residual: res,
                dq_r: s.dq_r.clone(),
                clamped: 0,
                cases: s.cases.clone(),
            }
        });
        Summary {
            contacts: a.contacts.len(),
            links: a.contacts.iter().map(|c| c.link.clone()).collect(),
            force_closure: a.quality.force_closure,
            epsilon_l1: a.quality.epsilon_l1.value,
            sigma_min_g: a.quality.sigma_min_g,
            isotropy: a.quality.isotropy,
            squeeze_space: space.to_string(),
            squeeze,
        }
    }
}

/// Analyses the grasp `pipe`'s target hand makes on `object` at posture `q`, where `pieces`
/// touched (per finger), with the squeeze commanded through [`pipeline_synergies`].
pub fn analyze_on_pipeline(
    pipe: &mut synhand_core::Pipeline,
    q: &[f64],
    object: &synhand_core::contact::Object,
    pieces: &[Vec<usize>],
    settings: &GraspSettings,
    properties: &ObjectProperties,
    options: &Options,
) -> Result<(Analysis, &'static str), GraspError> {
    let hand = pipe.target_hand().clone();
    let moves = contact_actuators(hand.as_ref(), q, pieces)?;
    let (s, names, space) = pipeline_synergies(pipe, &moves, settings.squeeze_through)?;
    let a = analyze_closing(
        hand.as_ref(),
        q,
        object,
        pieces,
        s,
        names,
        settings,
        properties,
        options,
    )?;
    Ok((a, space))
}

/// Analyses the grasp `hand` makes on `object` at posture `q`, where `pieces` touched (per
/// finger), driven through the synergy matrix `s` (its rows of actuators that move no contact
/// should be zero: see [`contact_actuators`]).
#[allow(clippy::too_many_arguments)]
pub fn analyze_closing(
    hand: &dyn HandKinematics,
    q: &[f64],
    object: &synhand_core::contact::Object,
    pieces: &[Vec<usize>],
    s: Mat<f64>,
    names: Vec<String>,
    settings: &GraspSettings,
    properties: &ObjectProperties,
    options: &Options,
) -> Result<Analysis, GraspError> {
    let contacts = contacts::contacts_from_closing(
        hand,
        q,
        object,
        pieces,
        synhand_core::contact::DEFAULT_FINGER_RADIUS,
        settings.contact_model,
    )?;
    let grasp = Grasp {
        hand,
        q: q.to_vec(),
        contacts,
        centre: Point3::from(object.pose.translation.vector),
        synergies: s,
        synergy_names: names,
    };
    analyze(&grasp, settings, properties, options)
}

/// `S` with the rows of actuators that `moves` marks false set to zero.
pub fn masked(mut s: Mat<f64>, moves: &[bool]) -> Mat<f64> {
    for (r, m) in moves.iter().enumerate() {
        if !m {
            for c in 0..s.ncols() {
                s[(r, c)] = 0.0;
            }
        }
    }
    s
}
