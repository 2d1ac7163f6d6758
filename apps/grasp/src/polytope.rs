//! Ferrari–Canny ε without the whole hull: an inner polytope grown toward the origin's nearest
//! facet.
//!
//! ε is the distance from the origin to the boundary of the grasp wrench space `P` (the convex
//! hull of a point set `W`, given here by its support function `h(d) = max_{w ∈ P} d·w`).
//! Qhull computes every facet of `P` — for 5 hard contacts with 8-edge cones, about 1 700
//! facets in 6-D, 3–6 ms — but only the nearest one matters. The algorithm of Zheng ("An
//! efficient algorithm for a grasp quality measure", IEEE T-RO 29(2), 2013; in collision
//! detection, the expanding polytope algorithm of van den Bergen) keeps a polytope
//! `Q = conv(S)`, `S ⊂ P`, and repeats:
//!
//! 1. take the facet `F` of `Q` nearest the origin (unit outward normal `n`, offset `b = n·x`
//!    on `F`);
//! 2. query the support point `s` of `P` in `n`;
//! 3. if `n·s ≤ b` (to a tolerance), `F`'s plane supports all of `P`: it is a facet plane of `P`,
//!    so `ε ≤ b`, and `ε ≥ b` because `Q ⊂ P`: **`ε = b` exactly** (`0` when `b ≤ 0`: the origin
//!    is not inside `P`); otherwise add `s` to `Q` (beneath–beyond: the facets that see `s` are
//!    replaced by the cone from `s` to their horizon) and go on.
//!
//! Every step adds a point of `P` strictly beyond `Q`; for a finite `W` that ends after at most
//! `|W|` steps with the same ε as the full hull (the tests compare with Qhull's). For the L∞
//! space (the Minkowski sum of the contacts' hulls with the origin) the support point is the sum
//! of each contact's support point or the origin, so the sum, up to 9⁵ points for 5 contacts, is
//! never formed.
//!
//! The polytope is simplicial (facets of 6 vertices, in general position up to the tolerance);
//! each step checks that the horizon is a closed 4-manifold and that the new facets are not flat,
//! and reports [`Degenerate`] otherwise, so that the caller can fall back to Qhull, which merges
//! degenerate facets exactly.

use nalgebra::SVector;

/// A point of the 6-D wrench space.
pub type V6 = SVector<f64, 6>;

/// The polytope could not be grown consistently in floating point (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Degenerate;

/// The answer: ε, and the size of the inner polytope that certified it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InnerEpsilon {
    /// ε (0 when the origin is not strictly inside).
    pub value: f64,
    /// Facets of the inner polytope at the end.
    pub facets: usize,
    /// Its vertices (points of the wrench space added).
    pub points: usize,
}

/// A simplicial facet: its vertices (indices into the points, ascending), unit outward normal
/// and offset.
#[derive(Debug, Clone, Copy)]
struct Facet {
    v: [u32; 6],
    n: V6,
    b: f64,
}

/// The most facets the inner polytope may reach before it reports [`Degenerate`].
pub const MAX_FACETS: usize = 200_000;

/// The most points it may gather (indices are packed in 12 bits).
pub const MAX_POINTS: usize = 4096;

/// ε of the convex set whose support point in a direction `support` returns (a point of the set
/// maximising `d·x`). `scale` is the size of the set (its largest point norm); distances below
/// `1e-10 · scale` count as zero. `Ok(None)` when the set is not full-dimensional.
pub fn epsilon(
    support: impl Fn(&V6) -> V6,
    scale: f64,
) -> Result<Option<InnerEpsilon>, Degenerate> {
    let tol = 1e-10 * scale.max(f64::MIN_POSITIVE);
    let Some(simplex) = initial_simplex(&support, tol) else {
        return Ok(None);
    };
    let mut points: Vec<V6> = simplex.to_vec();
    let mut facets = simplex_facets(&simplex, tol)?;
    let interior = points.iter().sum::<V6>() / 7.0;
    // Scratch buffers, reused across steps.
    let mut visible: Vec<usize> = Vec::new();
    let mut ridges = Counts::default();
    let mut horizon: Vec<u64> = Vec::new();
    let mut faces = Counts::default();
    loop {
        let (nearest, f) = facets
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.b.total_cmp(&b.1.b))
            .map(|(i, f)| (i, *f))
            .expect("a polytope has facets");
        let s = support(&f.n);
        let beyond = f.n.dot(&s) - f.b;
        if beyond <= tol {
            return Ok(Some(InnerEpsilon {
                value: f.b.max(0.0),
                facets: facets.len(),
                points: points.len(),
            }));
        }
        // Beneath–beyond: the facets that see s, their horizon, the cone from s.
        visible.clear();
        visible.extend(
            facets
                .iter()
                .enumerate()
                .filter(|(_, g)| g.n.dot(&s) - g.b > tol)
                .map(|(i, _)| i),
        );
        debug_assert!(visible.contains(&nearest));
        ridges.reset(visible.len() * 6);
        for &i in &visible {
            let v = facets[i].v;
            for omit in 0..6 {
                ridges.add(pack(without::<6, 5>(&v, omit)));
            }
        }
        // A ridge of one visible facet is on the horizon; of two, inside the visible region;
        // of more, the complex is broken.
        horizon.clear();
        for (key, count) in ridges.entries() {
            match count {
                1 => horizon.push(key),
                2 => {}
                _ => return Err(Degenerate),
            }
        }
        // The horizon must be a closed 4-manifold: each of its 3-faces in exactly two ridges.
        faces.reset(horizon.len() * 5);
        for r in &horizon {
            let r: [u32; 5] = unpack(*r);
            for omit in 0..5 {
                faces.add(pack(without::<5, 4>(&r, omit)));
            }
        }
        if horizon.is_empty() || faces.entries().any(|(_, count)| count != 2) {
            return Err(Degenerate);
        }
        if points.len() >= MAX_POINTS {
            return Err(Degenerate);
        }
        let si = points.len() as u32;
        points.push(s);
        // Remove the visible facets (found in ascending order; highest index first, so that
        // swap_remove keeps the rest).
        for &i in visible.iter().rev() {
            facets.swap_remove(i);
        }
        for chunk in horizon.chunks(LANES) {
            let mut v = [[0u32; 6]; LANES];
            for (vk, r) in v.iter_mut().zip(chunk) {
                let r: [u32; 5] = unpack(*r);
                *vk = [r[0], r[1], r[2], r[3], r[4], si];
            }
            let normals = cofactor_normals(&v, &points);
            for (vk, n) in v.iter().zip(normals).take(chunk.len()) {
                facets.push(facet(*vk, n, &points, &interior, tol)?);
            }
        }
        if facets.len() > MAX_FACETS {
            return Err(Degenerate);
        }
    }
}

/// How often each key (a packed ridge or face) occurs in one step: an open-addressing table
/// reused across steps (only the slots used are cleared), linear in the keys.
#[derive(Default)]
struct Counts {
    keys: Vec<u64>,
    counts: Vec<u32>,
    used: Vec<usize>,
    shift: u32,
}

impl Counts {
    const EMPTY: u64 = u64::MAX;

    /// Empties the table, sized for `n` keys.
    fn reset(&mut self, n: usize) {
        let cap = (2 * n).next_power_of_two().max(16);
        if self.keys.len() < cap {
            self.keys = vec![Self::EMPTY; cap];
            self.counts = vec![0; cap];
            self.shift = 64 - cap.trailing_zeros();
        } else {
            for &i in &self.used {
                self.keys[i] = Self::EMPTY;
                self.counts[i] = 0;
            }
        }
        self.used.clear();
    }

    fn add(&mut self, key: u64) {
        let mask = self.keys.len() - 1;
        // Fibonacci hashing: the top bits of key × 2⁶⁴/φ.
        let mut i = (key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> self.shift) as usize & mask;
        loop {
            if self.keys[i] == key {
                self.counts[i] += 1;
                return;
            }
            if self.keys[i] == Self::EMPTY {
                self.keys[i] = key;
                self.counts[i] = 1;
                self.used.push(i);
                return;
            }
            i = (i + 1) & mask;
        }
    }

    /// The keys with their counts, in the order they were first added.
    fn entries(&self) -> impl Iterator<Item = (u64, u32)> + '_ {
        self.used.iter().map(|&i| (self.keys[i], self.counts[i]))
    }
}

/// `v` without its `omit`-th entry.
fn without<const N: usize, const M: usize>(v: &[u32; N], omit: usize) -> [u32; M] {
    let mut out = [0; M];
    let mut k = 0;
    for (i, x) in v.iter().enumerate() {
        if i != omit {
            out[k] = *x;
            k += 1;
        }
    }
    out
}

/// Ascending vertex indices (each below [`MAX_POINTS`]) packed in 12 bits each, so that
/// sorting the keys sorts the index lists.
fn pack<const M: usize>(v: [u32; M]) -> u64 {
    v.iter().fold(0u64, |k, x| k << 12 | *x as u64)
}

fn unpack<const M: usize>(mut k: u64) -> [u32; M] {
    let mut out = [0; M];
    for x in out.iter_mut().rev() {
        *x = (k & 0xfff) as u32;
        k >>= 12;
    }
    out
}

/// The facet through the points `v`, its normal pointing away from `interior`.
///
/// `normal` is [`cofactor_normals`]' answer: the generalised cross product of the five edges
/// `e_k = v_k − v₀` (`n_j = (−1)^j det E₋ⱼ`, the cofactors of the 5 × 6 edge matrix, computed by
/// expanding the minors of the lower rows once for every column set: 180 multiply–adds, no
/// division), unit, and whether it is orthogonal to every edge to 1e-12 of their lengths. Where
/// it is not (nearly dependent edges) it is computed again by Gram–Schmidt, and an edge whose
/// residual is below `tol` means the six points are not affinely independent.
fn facet(
    v: [u32; 6],
    normal: (V6, bool),
    points: &[V6],
    interior: &V6,
    tol: f64,
) -> Result<Facet, Degenerate> {
    let p0 = points[v[0] as usize];
    let (n, orthogonal) = normal;
    let mut n = if orthogonal {
        n
    } else {
        let e: [V6; 5] = std::array::from_fn(|k| points[v[k + 1] as usize] - p0);
        gram_schmidt_normal(&e, tol)?
    };
    let mut b = n.dot(&p0);
    if n.dot(interior) > b {
        n = -n;
        b = -b;
    }
    if b - n.dot(interior) <= tol {
        // The interior point lies on the plane: the facet is flat.
        return Err(Degenerate);
    }
    Ok(Facet { v, n, b })
}

/// For each set of `K` of the 6 columns (bit `c` for column `c`), the expansion of its minor
/// along its first row: `K` terms (column, the set without it), signs alternating.
struct Expansion<const K: usize, const N: usize> {
    mask: [u8; N],
    terms: [[(u8, u8); K]; N],
}

const fn expansion<const K: usize, const N: usize>() -> Expansion<K, N> {
    let mut out = Expansion {
        mask: [0; N],
        terms: [[(0, 0); K]; N],
    };
    let (mut m, mut k) = (0u32, 0);
    while m < 64 {
        if m.count_ones() == K as u32 {
            out.mask[k] = m as u8;
            let (mut c, mut t) = (0, 0);
            while c < 6 {
                if m >> c & 1 == 1 {
                    out.terms[k][t] = (c as u8, (m & !(1 << c)) as u8);
                    t += 1;
                }
                c += 1;
            }
            k += 1;
        }
        m += 1;
    }
    out
}

const PAIRS: Expansion<2, 15> = expansion();
const TRIPLES: Expansion<3, 20> = expansion();
const QUADS: Expansion<4, 15> = expansion();
const QUINTS: Expansion<5, 6> = expansion();

/// Facets whose normals are computed together, one per SIMD lane.
const LANES: usize = 4;

/// `minor[mask][l]` for every set `mask` of `K` columns: the expansion along `row` of each
/// lane's smaller minors.
#[inline(always)]
fn expand<const K: usize, const N: usize>(
    x: &Expansion<K, N>,
    row: &[[f64; LANES]; 6],
    minor: &mut [[f64; LANES]; 64],
) {
    for (mask, terms) in x.mask.iter().zip(&x.terms) {
        let mut sum = [0.0; LANES];
        for (t, (c, sub)) in terms.iter().enumerate() {
            let (r, m) = (&row[*c as usize], minor[*sub as usize]);
            for l in 0..LANES {
                let term = r[l] * m[l];
                sum[l] += if t % 2 == 0 { term } else { -term };
            }
        }
        minor[*mask as usize] = sum;
    }
}

/// The cofactor normals (see [`facet`]) of up to [`LANES`] facets at once, lane by lane.
#[inline(always)]
fn cofactors(v: &[[u32; 6]; LANES], points: &[V6]) -> [(V6, bool); LANES] {
    // rows[k][c][l]: edge k, coordinate c, facet l.
    let mut rows = [[[0.0; LANES]; 6]; 5];
    for (l, vl) in v.iter().enumerate() {
        let p0 = points[vl[0] as usize];
        for k in 0..5 {
            let e = points[vl[k + 1] as usize] - p0;
            for c in 0..6 {
                rows[k][c][l] = e[c];
            }
        }
    }
    let mut minor = [[0.0; LANES]; 64];
    for c in 0..6 {
        minor[1 << c] = rows[4][c];
    }
    expand(&PAIRS, &rows[3], &mut minor);
    expand(&TRIPLES, &rows[2], &mut minor);
    expand(&QUADS, &rows[1], &mut minor);
    expand(&QUINTS, &rows[0], &mut minor);
    // n[j][l], then per lane whether n is orthogonal to every edge to 1e-12 of their lengths
    // ((n·e_k)² ≤ 1e-24 |n|² |e_k|²).
    let mut n = [[0.0; LANES]; 6];
    for (j, nj) in n.iter_mut().enumerate() {
        *nj = minor[(63 & !(1u8 << j)) as usize];
        if j % 2 == 1 {
            for x in nj.iter_mut() {
                *x = -*x;
            }
        }
    }
    let mut norm2 = [0.0; LANES];
    for nj in &n {
        for l in 0..LANES {
            norm2[l] += nj[l] * nj[l];
        }
    }
    let mut orthogonal = [true; LANES];
    for row in &rows {
        let (mut d, mut e2) = ([0.0; LANES], [0.0; LANES]);
        for (rc, nc) in row.iter().zip(&n) {
            for l in 0..LANES {
                d[l] += rc[l] * nc[l];
                e2[l] += rc[l] * rc[l];
            }
        }
        for l in 0..LANES {
            orthogonal[l] &= d[l] * d[l] <= 1e-24 * norm2[l] * e2[l];
        }
    }
    std::array::from_fn(|l| {
        let ok = orthogonal[l] && norm2[l] > 0.0;
        let inv = if ok { 1.0 / norm2[l].sqrt() } else { 0.0 };
        (V6::from_fn(|j, _| n[j][l] * inv), ok)
    })
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn cofactors_avx2(v: &[[u32; 6]; LANES], points: &[V6]) -> [(V6, bool); LANES] {
    cofactors(v, points)
}

/// [`cofactors`], with the lanes in one AVX2 register where the CPU has it (the workspace
/// builds for baseline x86-64).
fn cofactor_normals(v: &[[u32; 6]; LANES], points: &[V6]) -> [(V6, bool); LANES] {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { cofactors_avx2(v, points) };
    }
    cofactors(v, points)
}

/// The unit normal of the edges by modified Gram–Schmidt (reorthogonalised where it cancels):
/// the coordinate axis least in their span less its part in it.
fn gram_schmidt_normal(e: &[V6; 5], tol: f64) -> Result<V6, Degenerate> {
    let mut q = [V6::zeros(); 5];
    for k in 0..5 {
        let mut x = e[k];
        let before = x.norm();
        orthogonalise(&mut x, &q[..k]);
        let mut norm = x.norm();
        if norm < 0.5 * before {
            // Cancellation: once more ("twice is enough", Kahan–Parlett).
            orthogonalise(&mut x, &q[..k]);
            norm = x.norm();
        }
        if norm <= tol {
            return Err(Degenerate);
        }
        q[k] = x / norm;
    }
    // The axis a with the least Σ_j q_j[a]², i.e. the largest residual 1 − Σ_j q_j[a]².
    let mut weight = [0.0; 6];
    for qj in &q {
        for (w, x) in weight.iter_mut().zip(qj.iter()) {
            *w += x * x;
        }
    }
    let axis = (0..6)
        .min_by(|&a, &b| weight[a].total_cmp(&weight[b]))
        .unwrap_or(0);
    let mut n = V6::zeros();
    n[axis] = 1.0;
    orthogonalise(&mut n, &q);
    orthogonalise(&mut n, &q);
    Ok(n / n.norm())
}

/// `e` less its parts along the orthonormal `q` (one modified Gram–Schmidt pass).
fn orthogonalise(e: &mut V6, q: &[V6]) {
    for qj in q {
        *e -= qj * qj.dot(e);
    }
}

/// The seven facets of a simplex (each omits one vertex), oriented away from its centroid.
fn simplex_facets(p: &[V6; 7], tol: f64) -> Result<Vec<Facet>, Degenerate> {
    let interior = p.iter().sum::<V6>() / 7.0;
    let mut facets = Vec::with_capacity(64);
    for omit in 0..7u32 {
        let mut v = [0u32; 6];
        let mut k = 0;
        for i in 0..7u32 {
            if i != omit {
                v[k] = i;
                k += 1;
            }
        }
        let n = cofactor_normals(&[v; LANES], p)[0];
        facets.push(facet(v, n, p, &interior, tol)?);
    }
    Ok(facets)
}

/// Seven affinely independent points of the set, each the support point in a direction
/// orthogonal to the previous ones' affine hull; `None` when the set is flatter than 6-D.
fn initial_simplex(support: &impl Fn(&V6) -> V6, tol: f64) -> Option<[V6; 7]> {
    let first = support(&V6::from_element(1.0));
    let mut pts = [first; 7];
    // An orthonormal basis of the affine hull's directions so far.
    let mut basis: Vec<V6> = Vec::with_capacity(6);
    for slot in pts.iter_mut().skip(1) {
        let mut found = None;
        // Directions orthogonal to the hull: the coordinate axes less their parts in the
        // basis, largest residual first.
        let mut candidates: Vec<V6> = (0..6)
            .map(|a| {
                let mut u = V6::zeros();
                u[a] = 1.0;
                for q in &basis {
                    u -= q * q.dot(&u);
                }
                u
            })
            .filter(|u| u.norm() > 1e-6)
            .collect();
        candidates.sort_by(|a, b| b.norm().total_cmp(&a.norm()));
        for u in candidates {
            let u = u.normalize();
            for d in [u, -u] {
                let s = support(&d);
                if d.dot(&(s - first)) > tol {
                    found = Some(s);
                    break;
                }
            }
            if found.is_some() {
                break;
            }
        }
        let s = found?;
        let mut e = s - first;
        for q in &basis {
            e -= q * q.dot(&e);
        }
        basis.push(e.normalize());
        *slot = s;
    }
    Some(pts)
}

/// The support point of a finite point set.
pub fn support_of_points(points: &[V6]) -> impl Fn(&V6) -> V6 + '_ {
    move |d| {
        let mut best = points[0];
        let mut h = f64::NEG_INFINITY;
        for p in points {
            let v = d.dot(p);
            if v > h {
                h = v;
                best = *p;
            }
        }
        best
    }
}

/// The support point of the Minkowski sum of the sets `conv({0} ∪ W_c)`: the sum of each
/// contact's support point, or the origin where every one of its points is behind `d`.
pub fn support_of_sum(contacts: &[Vec<V6>]) -> impl Fn(&V6) -> V6 + '_ {
    move |d| {
        let mut sum = V6::zeros();
        for w in contacts {
            let mut best = V6::zeros();
            let mut h = 0.0;
            for p in w {
                let v = d.dot(p);
                if v > h {
                    h = v;
                    best = *p;
                }
            }
            sum += best;
        }
        sum
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cross_polytope_has_its_inradius() {
        let mut pts = Vec::new();
        for i in 0..6 {
            for s in [-2.0, 2.0] {
                let mut p = V6::zeros();
                p[i] = s;
                pts.push(p);
            }
        }
        let e = epsilon(support_of_points(&pts), 2.0).unwrap().unwrap();
        assert!((e.value - 2.0 / 6f64.sqrt()).abs() < 1e-12, "{e:?}");
    }

    #[test]
    fn a_cube_has_its_half_width_and_a_shifted_one_none() {
        let mut pts = Vec::new();
        for bits in 0..64u32 {
            pts.push(V6::from_fn(
                |i, _| if bits >> i & 1 == 1 { 1.5 } else { -1.0 },
            ));
        }
        let e = epsilon(support_of_points(&pts), 3.0).unwrap().unwrap();
        assert!((e.value - 1.0).abs() < 1e-12, "{e:?}");
        for p in pts.iter_mut() {
            p[3] += 1.0 + 1e-3;
        }
        let e = epsilon(support_of_points(&pts), 3.0).unwrap().unwrap();
        assert_eq!(e.value, 0.0);
    }

    #[test]
    fn cofactor_normals_agree_with_gram_schmidt_on_either_code_path() {
        let mut rng = synhand_core::rng::Rng::new(5);
        let points: Vec<V6> = (0..24).map(|_| V6::from_fn(|_, _| rng.normal())).collect();
        let v: [[u32; 6]; LANES] =
            std::array::from_fn(|l| std::array::from_fn(|k| (l * 6 + k) as u32));
        let dispatched = cofactor_normals(&v, &points);
        let baseline = cofactors(&v, &points);
        for l in 0..LANES {
            let (n, ok) = dispatched[l];
            assert!(ok, "lane {l}");
            assert!(
                (n - baseline[l].0).norm() < 1e-14,
                "lane {l}: AVX2 and baseline differ"
            );
            let p0 = points[v[l][0] as usize];
            let e: [V6; 5] = std::array::from_fn(|k| points[v[l][k + 1] as usize] - p0);
            let gs = gram_schmidt_normal(&e, 1e-12).unwrap();
            assert!(
                (n - gs).norm() < 1e-12 || (n + gs).norm() < 1e-12,
                "lane {l}: {n:?} vs {gs:?}"
            );
        }
    }

    #[test]
    fn a_flat_set_has_no_simplex() {
        let pts: Vec<V6> = (0..20)
            .map(|i| V6::new(i as f64, (i * i) as f64, 1.0, -(i as f64), 0.0, 0.0))
            .collect();
        assert_eq!(epsilon(support_of_points(&pts), 400.0), Ok(None));
    }
}
