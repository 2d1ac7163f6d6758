//! Grasp quality measures, each with its reference.
//!
//! - **Primitive wrenches** ([`primitive_wrenches`]): each contact's friction cone linearised
//!   into `m` edges, unit normal force (Ferrari and Canny, "Planning optimal grasps", ICRA 1992;
//!   Miller and Allen's GraspIt!). A frictionless contact has the one wrench of its normal; a
//!   hard finger `m` edges `f_j = n + μ (cos θ_j t₁ + sin θ_j t₂)`, `θ_j = 2πj/m`; a soft
//!   finger those and the two pure torsions `n ± γ n` about the normal (the linearised
//!   elliptic soft-finger model of Howe and Cutkosky, with `γ` the `[grasp]
//!   torsional_friction`). A wrench is `[f; (c − o) × f / ρ]`: moments are divided by the
//!   **torque scale** `ρ`, by default the largest distance from the object centre to a contact
//!   (as GraspIt! divides by the object's largest radius), so ε is in newtons per newton of
//!   normal force and does not depend on the object's size.
//! - **Force closure**: the primitive wrenches positively span ℝ⁶, i.e. the origin lies strictly
//!   inside their convex hull (ε_L1 > 0).
//! - **Ferrari–Canny ε**: the radius of the largest ball about the origin inside the grasp wrench
//!   space: the convex hull of the union of the primitive wrenches (L1: the sum of normal forces
//!   is at most 1) or of their Minkowski sum with the origin (L∞: every normal force at most
//!   1). `ε = min_facets (−offset)`: by the inner polytope ([`crate::polytope`]), which builds
//!   only the facets near the origin, or from every facet of Qhull's hull (the fallback for
//!   flat or degenerate sets and the tests' reference, equal to 1e-9).
//! - **σ_min(G)** and the isotropy index `σ_min/σ_max` of the grasp matrix (Kim et al., 2001;
//!   SynGrasp's `SGminSVG`, `SGgraspIsotropyIndex`).
//! - **Manipulability ellipsoid of J S** (SynGrasp's `SGmanipEllipsoid` with synergies): the
//!   contact-point velocities reachable by unit-norm synergy velocities, `{J S ż : ‖ż‖ ≤ 1}`:
//!   its semi-axes are the singular values of `J S`.

use crate::contacts::Contact;
use crate::linalg;
use crate::polytope::{self, V6};
use crate::GraspError;
use faer::MatRef;
use nalgebra::{Point3, Vector3};
use serde::Serialize;
use synhand_core::grasp::ContactModel;

/// The wrenches of one contact at unit normal force (6 numbers each: force, moment / ρ).
pub type Wrench = [f64; 6];

/// Parameters of the wrench spaces.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ConeSettings {
    /// μ.
    pub friction: f64,
    /// Edges per cone.
    pub edges: usize,
    /// γ, metres (soft fingers).
    pub torsional_friction: f64,
    /// ρ, metres.
    pub torque_scale: f64,
}

/// The default torque scale: the largest distance from `centre` to a contact (at least 1 mm).
pub fn default_torque_scale(contacts: &[Contact], centre: &Point3<f64>) -> f64 {
    contacts
        .iter()
        .map(|c| (c.point - centre).norm())
        .fold(1e-3, f64::max)
}

/// Per contact, its primitive wrenches (see the module docs).
pub fn primitive_wrenches(
    contacts: &[Contact],
    centre: &Point3<f64>,
    s: &ConeSettings,
) -> Vec<Vec<Wrench>> {
    let w = |c: &Contact, f: Vector3<f64>, torsion: f64| -> Wrench {
        let m = ((c.point - centre).cross(&f) + c.normal * torsion) / s.torque_scale;
        [f.x, f.y, f.z, m.x, m.y, m.z]
    };
    contacts
        .iter()
        .map(|c| match c.model {
            ContactModel::Frictionless => vec![w(c, c.normal, 0.0)],
            ContactModel::HardFinger | ContactModel::SoftFinger => {
                let (t1, t2) = c.tangents();
                let mut out: Vec<Wrench> = (0..s.edges)
                    .map(|j| {
                        let th = 2.0 * std::f64::consts::PI * j as f64 / s.edges as f64;
                        w(
                            c,
                            c.normal + (t1 * th.cos() + t2 * th.sin()) * s.friction,
                            0.0,
                        )
                    })
                    .collect();
                if c.model == ContactModel::SoftFinger {
                    for sign in [1.0, -1.0] {
                        out.push(w(c, c.normal, sign * s.torsional_friction));
                    }
                }
                out
            }
        })
        .collect()
}

/// Why ε is 0 or was not computed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Epsilon {
    /// ε (0 when the origin is not strictly inside).
    pub value: f64,
    /// The affine dimension of the wrench points (6 for a full-dimensional space).
    pub dimension: usize,
    /// Facets of the hull (0 when it is flat).
    pub facets: usize,
    /// Points the hull was computed from (the inner polytope's vertices, for its method).
    pub points: usize,
    /// How it was computed: `"inner polytope"` (the facet nearest the origin, certified by the
    /// support function; [`crate::polytope`]) or `"qhull"` (every facet of the hull).
    pub method: &'static str,
}

/// Ferrari–Canny ε of the convex hull of `points` about the origin (see the module docs).
///
/// Qhull runs with its exact merging first; on nearly degenerate input (the wrenches of one
/// contact lie in a 3-D subspace, and Minkowski sums multiply such coincidences) it may stop
/// with a precision error, and then it runs again on joggled input (`QJ`: each coordinate moved
/// by about 1e-11 of the input's width), whose facets are exact for a perturbation of that size.
pub fn epsilon_of_hull(points: &[Wrench]) -> Result<Epsilon, GraspError> {
    let n = points.len();
    let dim = affine_dimension(points);
    if dim < 6 {
        return Ok(Epsilon {
            value: 0.0,
            dimension: dim,
            facets: 0,
            points: n,
            method: "qhull",
        });
    }
    let (eps, facets) = with_hull(points, |qh| {
        let mut eps = f64::INFINITY;
        let mut facets = 0;
        for f in qh.facets() {
            facets += 1;
            eps = eps.min(-f.offset());
        }
        (eps, facets)
    })?;
    Ok(Epsilon {
        value: eps.max(0.0),
        dimension: 6,
        facets,
        points: n,
        method: "qhull",
    })
}

/// Runs Qhull on `points` (exact merging, then joggled input if that fails) and reads the hull.
fn with_hull<T>(points: &[Wrench], read: impl Fn(&qhull::Qh) -> T) -> Result<T, GraspError> {
    let exact = qhull::Qh::builder()
        .compute(true)
        .build_from_iter(points.iter().copied());
    if let Ok(qh) = exact {
        return Ok(read(&qh));
    }
    let joggled = qhull::Qh::builder()
        .compute(true)
        .qhull_args(["QJ"])
        .map_err(|e| GraspError::Solver(format!("Qhull options: {e:?}")))?
        .build_from_iter(points.iter().copied());
    match joggled {
        Ok(qh) => Ok(read(&qh)),
        Err(e) => {
            let first = e
                .error_message
                .as_deref()
                .and_then(|m| {
                    m.lines()
                        .find(|l| l.starts_with("QH6"))
                        .or(m.lines().next())
                })
                .unwrap_or("no message")
                .to_string();
            Err(GraspError::Solver(format!(
                "Qhull failed on {} wrenches, exact and joggled: {first}",
                points.len()
            )))
        }
    }
}

/// The affine dimension of a point set (the rank of the points less their centroid).
pub fn affine_dimension(points: &[Wrench]) -> usize {
    if points.len() < 2 {
        return 0;
    }
    let mut c = [0.0; 6];
    for p in points {
        for k in 0..6 {
            c[k] += p[k] / points.len() as f64;
        }
    }
    let m = faer::Mat::from_fn(points.len(), 6, |i, k| points[i][k] - c[k]);
    linalg::rank(m.as_ref())
}

/// ε for the L1 grasp wrench space: the hull of every contact's primitive wrenches, by the inner
/// polytope ([`crate::polytope`]; about 0.11 ms for 5 hard contacts with 8-edge cones), or by
/// Qhull's whole hull ([`epsilon_l1_qhull`]) where the set is flat or the inner polytope meets
/// a degenerate configuration.
pub fn epsilon_l1(wrenches: &[Vec<Wrench>]) -> Result<Epsilon, GraspError> {
    let points: Vec<V6> = wrenches
        .iter()
        .flatten()
        .map(|w| V6::from_column_slice(w))
        .collect();
    if points.len() >= 7 {
        let scale = points.iter().map(|p| p.norm()).fold(0.0, f64::max);
        // No simplex (a flat set) or a degenerate step: Qhull's path, which also reports the
        // set's dimension.
        if let Ok(Some(e)) = polytope::epsilon(polytope::support_of_points(&points), scale) {
            return Ok(inner(e, 6));
        }
    }
    epsilon_l1_qhull(wrenches)
}

/// ε for the L1 grasp wrench space from every facet of its hull (Qhull): the reference the
/// inner polytope is tested against.
pub fn epsilon_l1_qhull(wrenches: &[Vec<Wrench>]) -> Result<Epsilon, GraspError> {
    let all: Vec<Wrench> = wrenches.iter().flatten().copied().collect();
    epsilon_of_hull(&all)
}

fn inner(e: polytope::InnerEpsilon, dimension: usize) -> Epsilon {
    Epsilon {
        value: e.value,
        dimension,
        facets: e.facets,
        points: e.points,
        method: "inner polytope",
    }
}

/// ε for the L∞ grasp wrench space (every normal force at most 1): the Minkowski sum of each
/// contact's `conv({0} ∪ W_c)`, by the inner polytope on its support function (the sum is never
/// formed), or by Qhull ([`epsilon_linf_qhull`]) where the inner polytope meets a degenerate
/// configuration. `None` when that fallback would pass [`LINF_MAX_POINTS`].
pub fn epsilon_linf(wrenches: &[Vec<Wrench>]) -> Result<Option<Epsilon>, GraspError> {
    let all: Vec<Wrench> = wrenches.iter().flatten().copied().collect();
    // The sum contains the origin, so its affine hull is the span of the wrenches.
    let mut with_origin = all.clone();
    with_origin.push([0.0; 6]);
    let dim = affine_dimension(&with_origin);
    if dim < 6 {
        return Ok(Some(Epsilon {
            value: 0.0,
            dimension: dim,
            facets: 0,
            points: all.len(),
            method: "inner polytope",
        }));
    }
    let per_contact: Vec<Vec<V6>> = wrenches
        .iter()
        .map(|c| c.iter().map(|w| V6::from_column_slice(w)).collect())
        .collect();
    let scale: f64 = per_contact
        .iter()
        .map(|c| c.iter().map(|p| p.norm()).fold(0.0, f64::max))
        .sum();
    match polytope::epsilon(polytope::support_of_sum(&per_contact), scale) {
        Ok(Some(e)) => Ok(Some(inner(e, 6))),
        _ => epsilon_linf_qhull(wrenches),
    }
}

/// The most points an L∞ Minkowski sum may reach before its hull is given up.
pub const LINF_MAX_POINTS: usize = 200_000;

/// ε for the L∞ grasp wrench space from every facet of the hull of the Minkowski sum of each
/// contact's `conv({0} ∪ W_c)` (Qhull). The sum is built one contact at a time, keeping only
/// the vertices of each partial sum's hull once it is full-dimensional (a point that is not a
/// vertex of `A ⊕ B`'s hull is no vertex of `A ⊕ B ⊕ C`'s either). `None` when the sum would pass
/// [`LINF_MAX_POINTS`].
pub fn epsilon_linf_qhull(wrenches: &[Vec<Wrench>]) -> Result<Option<Epsilon>, GraspError> {
    let mut sum: Vec<Wrench> = vec![[0.0; 6]];
    for c in wrenches {
        if sum.len() * (c.len() + 1) > LINF_MAX_POINTS {
            return Ok(None);
        }
        let mut next = Vec::with_capacity(sum.len() * (c.len() + 1));
        for a in &sum {
            next.push(*a);
            for b in c {
                let mut p = *a;
                for k in 0..6 {
                    p[k] += b[k];
                }
                next.push(p);
            }
        }
        sum = hull_vertices(next)?;
    }
    epsilon_of_hull(&sum).map(Some)
}

/// The vertices of a full-dimensional point set's hull; the points themselves otherwise.
fn hull_vertices(points: Vec<Wrench>) -> Result<Vec<Wrench>, GraspError> {
    if points.len() <= 7 || affine_dimension(&points) < 6 {
        return Ok(points);
    }
    let out = with_hull(&points, |qh| {
        let mut out = Vec::new();
        for v in qh.vertices() {
            if let Some(p) = v.point() {
                let mut w = [0.0; 6];
                w.copy_from_slice(&p[..6]);
                out.push(w);
            }
        }
        out
    })?;
    Ok(out)
}

/// An ellipsoid given by its semi-axes (largest first) and their directions.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Ellipsoid {
    pub semi_axes: Vec<f64>,
    /// One unit direction per semi-axis.
    pub axes: Vec<Vec<f64>>,
    /// The volume of the ellipsoid in the space its axes span (`rank` dimensions).
    pub volume: f64,
    pub rank: usize,
}

/// The ellipsoid `{A x : ‖x‖ ≤ 1}` from `A`'s singular values, left singular vectors and rank.
pub fn ellipsoid_of(sigma: &[f64], u: MatRef<'_, f64>, rank: usize) -> Ellipsoid {
    let semi = sigma[..rank].to_vec();
    let axes = (0..rank)
        .map(|i| (0..u.nrows()).map(|r| u[(r, i)]).collect())
        .collect();
    Ellipsoid {
        volume: unit_ball_volume(rank) * semi.iter().product::<f64>(),
        semi_axes: semi,
        axes,
        rank,
    }
}

/// The ellipsoid `{A x : ‖x‖ ≤ 1}`.
pub fn ellipsoid(a: MatRef<'_, f64>) -> Ellipsoid {
    let (sigma, u) = linalg::svd_left(a);
    ellipsoid_of(
        &sigma,
        u.as_ref(),
        linalg::rank_of(a.nrows(), a.ncols(), &sigma),
    )
}

fn unit_ball_volume(r: usize) -> f64 {
    // V_0 = 1, V_1 = 2, V_r = 2π/r · V_{r−2}.
    let mut v = [1.0, 2.0];
    if r < 2 {
        return v[r];
    }
    let mut out = 0.0;
    for k in 2..=r {
        out = 2.0 * std::f64::consts::PI / k as f64 * v[k % 2];
        v[k % 2] = out;
    }
    out
}

/// σ_min and σ_max of `G` from its singular values (largest first): `G` is 6 × n_l, so σ_min is
/// the sixth (0 when n_l < 6).
pub fn grasp_matrix_extremes(sigma_g: &[f64]) -> (f64, f64) {
    let smax = sigma_g.first().copied().unwrap_or(0.0);
    (sigma_g.get(5).copied().unwrap_or(0.0), smax)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn epsilon_of_the_cross_polytope_is_its_inradius() {
        let mut pts = Vec::new();
        for i in 0..6 {
            for s in [-1.0, 1.0] {
                let mut p = [0.0; 6];
                p[i] = 2.0 * s;
                pts.push(p);
            }
        }
        let e = epsilon_of_hull(&pts).unwrap();
        // Facets x·(±1,…,±1) = 2: distance 2/√6.
        assert!((e.value - 2.0 / 6f64.sqrt()).abs() < 1e-9, "{e:?}");
        assert_eq!(e.facets, 64);
    }

    #[test]
    fn a_hull_that_misses_the_origin_or_is_flat_has_epsilon_zero() {
        let mut pts = Vec::new();
        for i in 0..6 {
            let mut p = [1.0; 6];
            p[i] = 2.0;
            pts.push(p);
        }
        pts.push([1.0; 6]);
        assert_eq!(epsilon_of_hull(&pts).unwrap().value, 0.0);
        let flat: Vec<Wrench> = (0..10)
            .map(|i| [i as f64, -(i as f64), 0.0, 0.0, 0.0, 1.0])
            .collect();
        let e = epsilon_of_hull(&flat).unwrap();
        assert_eq!((e.value, e.dimension), (0.0, 1));
    }

    #[test]
    fn unit_ball_volumes() {
        let pi = std::f64::consts::PI;
        assert!((unit_ball_volume(2) - pi).abs() < 1e-12);
        assert!((unit_ball_volume(3) - 4.0 / 3.0 * pi).abs() < 1e-12);
        assert!((unit_ball_volume(6) - pi.powi(3) / 6.0).abs() < 1e-12);
    }
}

#[cfg(test)]
mod textbook {
    use super::*;
    use crate::contacts::Contact;
    use std::f64::consts::PI;

    /// A contact on a sphere of radius `r` about the origin at direction `d`, normal inward.
    fn on_sphere(d: Vector3<f64>, model: ContactModel) -> Contact {
        let d = d.normalize();
        Contact {
            link: "l".into(),
            finger: None,
            point: Point3::from(d * 0.03),
            normal: -d,
            model,
            gap: 0.0,
        }
    }

    /// Three hard fingers at 120° about the z axis, at height `z` on the unit direction.
    fn ring(z: f64) -> Vec<Contact> {
        (0..3)
            .map(|k| {
                let a = 2.0 * PI * k as f64 / 3.0;
                on_sphere(Vector3::new(a.cos(), a.sin(), z), ContactModel::HardFinger)
            })
            .collect()
    }

    fn cones() -> ConeSettings {
        ConeSettings {
            friction: 0.5,
            edges: 8,
            torsional_friction: 0.005,
            torque_scale: 0.03,
        }
    }

    fn eps(contacts: &[Contact]) -> f64 {
        let o = Point3::origin();
        epsilon_l1(&primitive_wrenches(contacts, &o, &cones()))
            .unwrap()
            .value
    }

    #[test]
    fn two_antipodal_hard_fingers_are_not_force_closure_but_soft_fingers_are() {
        let hard = [
            on_sphere(Vector3::x(), ContactModel::HardFinger),
            on_sphere(-Vector3::x(), ContactModel::HardFinger),
        ];
        // Nothing resists a moment about the line through the two contacts.
        assert_eq!(eps(&hard), 0.0);
        let soft = [
            on_sphere(Vector3::x(), ContactModel::SoftFinger),
            on_sphere(-Vector3::x(), ContactModel::SoftFinger),
        ];
        assert!(eps(&soft) > 1e-3, "{}", eps(&soft));
    }

    #[test]
    fn three_frictional_contacts_at_120_degrees_are_force_closure() {
        let c = ring(0.0);
        assert!(eps(&c) > 1e-3, "{}", eps(&c));
        // Two of them are not.
        assert_eq!(eps(&c[..2]), 0.0);
    }

    #[test]
    fn a_frictionless_grasp_needs_seven_contacts() {
        // Contacts on the faces of a 4 cm cube, off the face centres so that they give moments.
        let faces = [
            (Vector3::new(1.0, 0.0, 0.0), Vector3::new(0.0, 0.01, 0.005)),
            (
                Vector3::new(-1.0, 0.0, 0.0),
                Vector3::new(0.0, -0.01, 0.005),
            ),
            (Vector3::new(0.0, 1.0, 0.0), Vector3::new(0.01, 0.0, -0.005)),
            (
                Vector3::new(0.0, -1.0, 0.0),
                Vector3::new(-0.01, 0.0, 0.005),
            ),
            (Vector3::new(0.0, 0.0, 1.0), Vector3::new(0.005, -0.01, 0.0)),
            (
                Vector3::new(0.0, 0.0, -1.0),
                Vector3::new(-0.005, 0.01, 0.0),
            ),
            (
                Vector3::new(1.0, 0.0, 0.0),
                Vector3::new(0.0, -0.01, -0.005),
            ),
            (
                Vector3::new(-1.0, 0.0, 0.0),
                Vector3::new(0.0, 0.01, -0.005),
            ),
            (Vector3::new(0.0, 1.0, 0.0), Vector3::new(-0.01, 0.0, 0.005)),
            (
                Vector3::new(0.0, -1.0, 0.0),
                Vector3::new(0.01, 0.0, -0.005),
            ),
            (Vector3::new(0.0, 0.0, 1.0), Vector3::new(-0.005, 0.01, 0.0)),
            (
                Vector3::new(0.0, 0.0, -1.0),
                Vector3::new(0.005, -0.01, 0.0),
            ),
        ];
        let c: Vec<Contact> = faces
            .iter()
            .map(|(n, off)| Contact {
                link: "l".into(),
                finger: None,
                point: Point3::from(n * 0.02 + off),
                normal: -n,
                model: ContactModel::Frictionless,
                gap: 0.0,
            })
            .collect();
        for k in 1..=6 {
            assert_eq!(eps(&c[..k]), 0.0, "{k} frictionless contacts");
        }
        assert!(eps(&c) > 1e-3, "twelve: {}", eps(&c));
    }

    #[test]
    fn linf_epsilon_is_at_least_l1_epsilon() {
        let c = ring(0.2);
        let w = primitive_wrenches(&c, &Point3::origin(), &cones());
        let l1 = epsilon_l1(&w).unwrap().value;
        let linf = epsilon_linf(&w).unwrap().unwrap().value;
        assert!(l1 > 0.0 && linf >= l1 - 1e-12, "{l1} {linf}");
    }
}

#[cfg(test)]
mod inner_polytope_against_qhull {
    use super::*;
    use crate::contacts::Contact;
    use synhand_core::rng::Rng;

    /// Contacts at random points of a sphere of radius 3 cm, normals inward tilted by about
    /// 0.1 rad, a mix of contact models.
    fn random_grasp(rng: &mut Rng, n: usize) -> Vec<Contact> {
        (0..n)
            .map(|_| {
                let d = Vector3::new(rng.normal(), rng.normal(), rng.normal()).normalize();
                let tilt = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 0.1;
                let model = match rng.next_u64() % 5 {
                    0 => ContactModel::Frictionless,
                    1 => ContactModel::SoftFinger,
                    _ => ContactModel::HardFinger,
                };
                Contact {
                    link: "l".into(),
                    finger: None,
                    point: Point3::from(d * 0.03),
                    normal: (-d + tilt).normalize(),
                    model,
                    gap: 0.0,
                }
            })
            .collect()
    }

    #[test]
    fn l1_epsilon_equals_qhulls_on_random_grasps() {
        let mut rng = Rng::new(7);
        let (mut inner, mut closure, mut full) = (0, 0, 0);
        let cases = 300;
        for case in 0..cases {
            let n = 2 + (rng.next_u64() % 6) as usize;
            let c = random_grasp(&mut rng, n);
            let cones = ConeSettings {
                friction: rng.range(0.1, 1.0),
                edges: 3 + (rng.next_u64() % 8) as usize,
                torsional_friction: 0.005,
                torque_scale: 0.03,
            };
            let w = primitive_wrenches(&c, &Point3::origin(), &cones);
            let a = epsilon_l1(&w).unwrap();
            let b = epsilon_l1_qhull(&w).unwrap();
            assert!(
                (a.value - b.value).abs() < 1e-9,
                "case {case}: {n} contacts, {} edges: inner {a:?}, Qhull {b:?}",
                cones.edges
            );
            if b.dimension == 6 {
                full += 1;
                inner += (a.method == "inner polytope") as usize;
            }
            closure += (b.value > 0.0) as usize;
        }
        // The comparison means something: many grasps are force closure, and the inner
        // polytope (not its Qhull fallback) answered nearly all full-dimensional ones.
        assert!(
            closure > cases / 4,
            "{closure} force-closure grasps of {cases}"
        );
        assert!(inner > full * 9 / 10, "inner polytope on {inner} of {full}");
    }

    #[test]
    fn linf_epsilon_equals_qhulls_on_small_random_grasps() {
        let mut rng = Rng::new(11);
        let mut closure = 0;
        for case in 0..12 {
            let n = 3 + (case % 2);
            let c = random_grasp(&mut rng, n);
            let cones = ConeSettings {
                friction: rng.range(0.3, 1.0),
                edges: 4,
                torsional_friction: 0.005,
                torque_scale: 0.03,
            };
            let w = primitive_wrenches(&c, &Point3::origin(), &cones);
            let a = epsilon_linf(&w).unwrap().unwrap();
            let b = epsilon_linf_qhull(&w).unwrap().unwrap();
            assert!(
                (a.value - b.value).abs() < 1e-9,
                "case {case}: inner {a:?}, Qhull {b:?}"
            );
            assert_eq!(a.method, "inner polytope", "case {case}");
            closure += (b.value > 0.0) as usize;
        }
        assert!(closure >= 3, "{closure} force-closure grasps");
    }
}
