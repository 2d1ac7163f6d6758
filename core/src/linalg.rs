//! Small dense linear-algebra helpers on faer (configure-time; these allocate).

use faer::{Mat, MatRef};

/// Rank tolerance used when none is given: `max(rows, cols) · σ_max · ε`, Octave's and numpy's
/// default for `pinv`.
pub fn default_rank_tolerance(a: MatRef<'_, f64>, sigma_max: f64) -> f64 {
    a.nrows().max(a.ncols()) as f64 * sigma_max * f64::EPSILON
}

/// The Moore–Penrose pseudo-inverse of `a` by SVD. Singular values at or below `tol` (absolute;
/// `None` for [`default_rank_tolerance`]) are treated as zero. With `damping = λ > 0` it is the
/// damped least-squares inverse `V diag(σ/(σ² + λ²)) Uᵀ` instead.
///
/// Returns the inverse and the rank kept.
pub fn pseudo_inverse(a: MatRef<'_, f64>, tol: Option<f64>, damping: f64) -> (Mat<f64>, usize) {
    let (m, n) = (a.nrows(), a.ncols());
    if m == 0 || n == 0 {
        return (Mat::zeros(n, m), 0);
    }
    let svd = match a.thin_svd() {
        Ok(s) => s,
        Err(_) => return (Mat::zeros(n, m), 0),
    };
    let s = svd.S().column_vector();
    let k = s.nrows();
    let smax = (0..k).map(|i| s[i]).fold(0.0, f64::max);
    let tol = tol.unwrap_or_else(|| default_rank_tolerance(a, smax));
    let u = svd.U();
    let v = svd.V();
    let mut out = Mat::zeros(n, m);
    let mut rank = 0;
    for i in 0..k {
        let si = s[i];
        if si <= tol {
            continue;
        }
        rank += 1;
        let f = if damping > 0.0 {
            si / (si * si + damping * damping)
        } else {
            1.0 / si
        };
        for c in 0..m {
            let uc = u[(c, i)] * f;
            if uc == 0.0 {
                continue;
            }
            for r in 0..n {
                out[(r, c)] += v[(r, i)] * uc;
            }
        }
    }
    (out, rank)
}

/// Singular values of `a`, largest first.
pub fn singular_values(a: MatRef<'_, f64>) -> Vec<f64> {
    let mut s = a.singular_values().unwrap_or_default();
    s.sort_by(|x, y| y.partial_cmp(x).unwrap_or(std::cmp::Ordering::Equal));
    s
}

/// Solves the convex quadratic programme `min ½ zᵀ H z − gᵀ z` subject to `A z ≤ b` by a primal
/// active-set method, from a feasible start `z0`.
///
/// Used for the joint-limit–constrained synergy decode (Xu et al., Eq. 19), where `H = EᵀE`,
/// `g = Eᵀ r` and the rows of `A` are the limit constraints on the reconstructed posture.
/// Returns `None` if `z0` is infeasible or the method does not converge.
///
/// Each iteration solves its equality-constrained step in range-space form, with `H`'s
/// Cholesky factor computed once and `H⁻¹ A_Wᵀ` kept as the working set changes:
/// `(A_W H⁻¹ A_Wᵀ) λ = A_W H⁻¹ r`, `p = H⁻¹ (r − A_Wᵀ λ)` (Nocedal and Wright, §16.5); no
/// allocation inside the iterations. Where `H` is not positive definite or the working set's
/// rows are dependent, it falls back to the KKT system solved by pseudo-inverse.
pub fn active_set_qp(
    h: MatRef<'_, f64>,
    g: &[f64],
    a: MatRef<'_, f64>,
    b: &[f64],
    z0: &[f64],
) -> Option<Vec<f64>> {
    let mut z = z0.to_vec();
    active_set_qp_in(&mut QpWorkspace::default(), h, g, a, b, &mut z).then_some(z)
}

/// The buffers of [`active_set_qp_in`], kept between calls: a solve no larger than the largest
/// one before allocates nothing (on the range-space path; the KKT fallback allocates).
#[derive(Debug, Default, Clone)]
pub struct QpWorkspace {
    /// `H`'s Cholesky factor, `k × k`.
    l: Vec<f64>,
    /// The working set (constraint rows held at equality).
    work: Vec<usize>,
    /// `H⁻¹ A_Wᵀ`, `A_W H⁻¹ A_Wᵀ`, and three `k`-vectors.
    buf: Vec<f64>,
    /// The feasible start, for the fallback.
    z0: Vec<f64>,
}

/// [`active_set_qp`] with its buffers in `ws`: `z` holds the feasible start on entry and the
/// solution on return (`true`); on `false` (an infeasible start, no convergence) its contents
/// are unspecified.
pub fn active_set_qp_in(
    ws: &mut QpWorkspace,
    h: MatRef<'_, f64>,
    g: &[f64],
    a: MatRef<'_, f64>,
    b: &[f64],
    z: &mut [f64],
) -> bool {
    ws.z0.clear();
    ws.z0.extend_from_slice(z);
    match active_set_qp_range_space(ws, h, g, a, b, z) {
        Qp::Solved => true,
        Qp::Failed => false,
        Qp::Degenerate => match active_set_qp_kkt(h, g, a, b, &ws.z0) {
            Some(sol) => {
                z.copy_from_slice(&sol);
                true
            }
            None => false,
        },
    }
}

enum Qp {
    Solved,
    Failed,
    Degenerate,
}

/// In-place Cholesky `m = L Lᵀ` of an `n × n` row-major matrix (lower triangle written);
/// `false` unless clearly positive definite.
#[inline(always)]
fn cholesky_in_place(m: &mut [f64], n: usize) -> bool {
    let scale = (0..n).map(|i| m[i * n + i].abs()).fold(0.0, f64::max);
    for j in 0..n {
        let mut d = m[j * n + j];
        for k in 0..j {
            d -= m[j * n + k] * m[j * n + k];
        }
        if !(d > 1e-13 * scale.max(f64::MIN_POSITIVE)) {
            return false;
        }
        let d = d.sqrt();
        m[j * n + j] = d;
        for i in j + 1..n {
            let mut v = m[i * n + j];
            for k in 0..j {
                v -= m[i * n + k] * m[j * n + k];
            }
            m[i * n + j] = v / d;
        }
    }
    true
}

/// Solves `L Lᵀ x = x` in place with the factor of [`cholesky_in_place`].
fn cholesky_solve(l: &[f64], n: usize, x: &mut [f64]) {
    cholesky_solve_many(l, n, x, 1);
}

/// The primal step of an active-set iteration: `z += α p` with the largest `α ≤ 1` that keeps
/// every constraint outside the working set satisfied; the constraint that blocks it, if any.
fn step_to_first_block(
    a: MatRef<'_, f64>,
    b: &[f64],
    work: &[usize],
    z: &mut [f64],
    p: &[f64],
) -> Option<usize> {
    let k = z.len();
    let dot_row = |i: usize, v: &[f64]| (0..k).map(|c| a[(i, c)] * v[c]).sum::<f64>();
    let mut alpha = 1.0;
    let mut block = None;
    for (i, bi) in b.iter().enumerate() {
        if work.contains(&i) {
            continue;
        }
        let ap = dot_row(i, p);
        if ap > 1e-14 {
            let s = (bi - dot_row(i, z)) / ap;
            if s < alpha {
                alpha = s.max(0.0);
                block = Some(i);
            }
        }
    }
    for (zc, pc) in z.iter_mut().zip(p) {
        *zc += alpha * pc;
    }
    block
}

fn active_set_qp_range_space(
    ws: &mut QpWorkspace,
    h: MatRef<'_, f64>,
    g: &[f64],
    a: MatRef<'_, f64>,
    b: &[f64],
    z: &mut [f64],
) -> Qp {
    let k = h.nrows();
    let m = a.nrows();
    let feas_tol = 1e-10;
    let dot_row = |i: usize, z: &[f64]| (0..k).map(|c| a[(i, c)] * z[c]).sum::<f64>();
    if (0..m).any(|i| dot_row(i, z) > b[i] + feas_tol * (1.0 + b[i].abs())) {
        return Qp::Failed;
    }
    let l = &mut ws.l;
    l.clear();
    l.resize(k * k, 0.0);
    for r in 0..k {
        for c in 0..k {
            l[r * k + c] = h[(r, c)];
        }
    }
    if !cholesky_in_place(l, k) {
        return Qp::Degenerate;
    }
    let l = &ws.l[..];
    // the working set, and column j of `t` = H⁻¹ a_{work[j]} (k values each); one buffer
    let work = &mut ws.work;
    work.clear();
    // at most k rows are held (a full working set is degenerate)
    work.reserve(k);
    let buf = &mut ws.buf;
    buf.clear();
    buf.resize(2 * k * k + 3 * k, 0.0);
    let (t, rest) = buf.split_at_mut(k * k);
    let (mm, rest) = rest.split_at_mut(k * k);
    let (y, rest) = rest.split_at_mut(k);
    let (p, lam) = rest.split_at_mut(k);
    for _ in 0..(50 * (m + k) + 50) {
        let nw = work.len();
        // y = H⁻¹ (g − H z)
        for r in 0..k {
            y[r] = g[r] - (0..k).map(|c| h[(r, c)] * z[c]).sum::<f64>();
        }
        cholesky_solve(l, k, y);
        p.copy_from_slice(y);
        if nw > 0 {
            // M = A_W H⁻¹ A_Wᵀ, λ = M⁻¹ A_W y
            for i in 0..nw {
                for j in 0..nw {
                    mm[i * nw + j] = (0..k).map(|c| a[(work[i], c)] * t[j * k + c]).sum();
                }
                lam[i] = dot_row(work[i], y);
            }
            if !cholesky_in_place(&mut mm[..nw * nw], nw) {
                return Qp::Degenerate;
            }
            cholesky_solve(&mm[..nw * nw], nw, &mut lam[..nw]);
            for (j, lj) in lam[..nw].iter().enumerate() {
                for c in 0..k {
                    p[c] -= t[j * k + c] * lj;
                }
            }
        }
        let pnorm = p.iter().map(|v| v * v).sum::<f64>().sqrt();
        let znorm = z.iter().map(|v| v * v).sum::<f64>().sqrt();
        if pnorm <= 1e-12 * (1.0 + znorm) {
            let mut worst = None;
            let mut worst_l = -1e-12;
            for (wi, &lw) in lam[..nw].iter().enumerate() {
                if lw < worst_l {
                    worst_l = lw;
                    worst = Some(wi);
                }
            }
            match worst {
                None => return Qp::Solved,
                Some(wi) => {
                    work.remove(wi);
                    t.copy_within((wi + 1) * k..nw * k, wi * k);
                }
            }
        } else {
            let block = step_to_first_block(a, b, work, z, p);
            if let Some(i) = block {
                if nw == k {
                    return Qp::Degenerate;
                }
                work.push(i);
                let col = &mut t[nw * k..(nw + 1) * k];
                for (c, v) in col.iter_mut().enumerate() {
                    *v = a[(i, c)];
                }
                cholesky_solve(l, k, col);
            }
        }
    }
    Qp::Failed
}

/// The same method with each step's KKT system solved by pseudo-inverse (the fallback for a
/// singular `H` or dependent active rows).
fn active_set_qp_kkt(
    h: MatRef<'_, f64>,
    g: &[f64],
    a: MatRef<'_, f64>,
    b: &[f64],
    z0: &[f64],
) -> Option<Vec<f64>> {
    let k = h.nrows();
    let m = a.nrows();
    let feas_tol = 1e-10;
    let dot_row = |i: usize, z: &[f64]| (0..k).map(|c| a[(i, c)] * z[c]).sum::<f64>();
    let mut z = z0.to_vec();
    if (0..m).any(|i| dot_row(i, &z) > b[i] + feas_tol * (1.0 + b[i].abs())) {
        return None;
    }
    let mut work: Vec<usize> = Vec::new();
    for _ in 0..(50 * (m + k) + 50) {
        // KKT: [H A_Wᵀ; A_W 0] [p; λ] = [g − Hz; 0]
        let nw = work.len();
        let kkt = Mat::from_fn(k + nw, k + nw, |r, c| match (r < k, c < k) {
            (true, true) => h[(r, c)],
            (true, false) => a[(work[c - k], r)],
            (false, true) => a[(work[r - k], c)],
            (false, false) => 0.0,
        });
        let rhs = Mat::from_fn(k + nw, 1, |r, _| {
            if r < k {
                g[r] - (0..k).map(|c| h[(r, c)] * z[c]).sum::<f64>()
            } else {
                0.0
            }
        });
        let (kinv, _) = pseudo_inverse(kkt.as_ref(), None, 0.0);
        let sol = &kinv * &rhs;
        let p: Vec<f64> = (0..k).map(|i| sol[(i, 0)]).collect();
        let pnorm = p.iter().map(|v| v * v).sum::<f64>().sqrt();
        let znorm = z.iter().map(|v| v * v).sum::<f64>().sqrt();
        if pnorm <= 1e-12 * (1.0 + znorm) {
            // multipliers
            let mut worst = None;
            let mut worst_l = -1e-12;
            for (wi, _) in work.iter().enumerate() {
                let l = sol[(k + wi, 0)];
                if l < worst_l {
                    worst_l = l;
                    worst = Some(wi);
                }
            }
            match worst {
                None => return Some(z),
                Some(wi) => {
                    work.remove(wi);
                }
            }
        } else {
            let block = step_to_first_block(a, b, &work, &mut z, &p);
            if let Some(i) = block {
                work.push(i);
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pinv_of_rank_deficient() {
        let a = Mat::from_fn(3, 2, |r, c| [[1.0, 2.0], [2.0, 4.0], [3.0, 6.0]][r][c]);
        let (p, rank) = pseudo_inverse(a.as_ref(), None, 0.0);
        assert_eq!(rank, 1);
        // A A⁺ A = A
        let back = &a * &p * &a;
        for r in 0..3 {
            for c in 0..2 {
                assert!((back[(r, c)] - a[(r, c)]).abs() < 1e-12);
            }
        }
    }

    /// The range-space iterations give the pseudo-inverse KKT method's answer on random Eq. 19
    /// problems (a random basis, limits around a mean, targets inside and far outside them).
    #[test]
    fn range_space_qp_agrees_with_the_kkt_method() {
        let mut s = 7u64;
        let mut rnd = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let mut solved = 0;
        for case in 0..300 {
            let d = 4 + case % 13;
            let k = 1 + case % d.min(6);
            let e = Mat::from_fn(d, k, |_, _| rnd());
            let h = e.transpose() * &e;
            let width: Vec<f64> = (0..d).map(|_| 0.05 + rnd().abs()).collect();
            let a = Mat::from_fn(
                2 * d,
                k,
                |r, c| if r < d { e[(r, c)] } else { -e[(r - d, c)] },
            );
            let b: Vec<f64> = (0..2 * d).map(|r| width[r % d]).collect();
            let target: Vec<f64> = (0..d).map(|_| 3.0 * rnd()).collect();
            let g: Vec<f64> = (0..k)
                .map(|c| (0..d).map(|r| e[(r, c)] * target[r]).sum())
                .collect();
            let z0 = vec![0.0; k];
            let fast = active_set_qp(h.as_ref(), &g, a.as_ref(), &b, &z0);
            let kkt = active_set_qp_kkt(h.as_ref(), &g, a.as_ref(), &b, &z0);
            match (fast, kkt) {
                (Some(x), Some(y)) => {
                    let gap = x
                        .iter()
                        .zip(&y)
                        .map(|(u, v)| (u - v).abs())
                        .fold(0.0, f64::max);
                    assert!(gap < 1e-8, "case {case} (d {d}, k {k}): {x:?} vs {y:?}");
                    solved += 1;
                }
                (x, y) => panic!("case {case}: {x:?} vs {y:?}"),
            }
        }
        assert_eq!(solved, 300);
        // a singular H falls back to the KKT method: min ½ (z0 + z1)² − 2 (z0 + z1), z ≤ 1
        let h = Mat::from_fn(2, 2, |_, _| 1.0);
        let a = Mat::<f64>::identity(2, 2);
        let z = active_set_qp(
            h.as_ref(),
            &[2.0, 2.0],
            a.as_ref(),
            &[1.0, 1.0],
            &[0.0, 0.0],
        )
        .unwrap();
        assert!((z[0] + z[1] - 2.0).abs() < 1e-9, "{z:?}");
    }

    #[test]
    fn qp_projects_onto_a_box() {
        // min ½|z|² − gᵀz, z ≤ 1 componentwise, −z ≤ 1: answer = clamp(g, −1, 1)
        let h = Mat::<f64>::identity(2, 2);
        let a = Mat::from_fn(4, 2, |r, c| {
            [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]][r][c]
        });
        let z =
            active_set_qp(h.as_ref(), &[3.0, -0.5], a.as_ref(), &[1.0; 4], &[0.0, 0.0]).unwrap();
        assert!(
            (z[0] - 1.0).abs() < 1e-12 && (z[1] + 0.5).abs() < 1e-12,
            "{z:?}"
        );
        assert!(
            active_set_qp(h.as_ref(), &[0.0, 0.0], a.as_ref(), &[1.0; 4], &[2.0, 0.0]).is_none()
        );
    }
}

/// `Σ aᵢ bᵢ` with four independent accumulators (so the compiler can vectorise it).
#[inline]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (mut s0, mut s1, mut s2, mut s3) = (0.0, 0.0, 0.0, 0.0);
    let chunks = n / 4;
    for i in 0..chunks {
        let k = 4 * i;
        s0 += a[k] * b[k];
        s1 += a[k + 1] * b[k + 1];
        s2 += a[k + 2] * b[k + 2];
        s3 += a[k + 3] * b[k + 3];
    }
    for k in 4 * chunks..n {
        s0 += a[k] * b[k];
    }
    (s0 + s1) + (s2 + s3)
}

/// Overwrites the row-major `n × nrhs` `x` with `(L Lᵀ)⁻¹ x`, `L` from [`cholesky_in_place`].
#[inline(always)]
fn cholesky_solve_many(l: &[f64], n: usize, x: &mut [f64], nrhs: usize) {
    for c in 0..nrhs {
        for i in 0..n {
            let mut v = x[i * nrhs + c];
            for p in 0..i {
                v -= l[i * n + p] * x[p * nrhs + c];
            }
            x[i * nrhs + c] = v / l[i * n + i];
        }
        for i in (0..n).rev() {
            let mut v = x[i * nrhs + c];
            for p in i + 1..n {
                v -= l[p * n + i] * x[p * nrhs + c];
            }
            x[i * nrhs + c] = v / l[i * n + i];
        }
    }
}

/// `trace((L Lᵀ)⁻¹) = ‖L⁻¹‖²_F` for `L` from [`cholesky_in_place`] (`n ≤ 8`; larger `n` is
/// treated as an unbounded trace, so the caller's bound fails).
#[inline(always)]
fn inverse_trace_of_factor(l: &[f64], n: usize) -> f64 {
    if n > 8 {
        return f64::INFINITY;
    }
    // Column c of L⁻¹ by forward substitution on e_c.
    let mut sum = 0.0;
    for c in 0..n {
        let mut col = [0.0; 8];
        for i in c..n {
            let mut v = if i == c { 1.0 } else { 0.0 };
            for p in c..i {
                v -= l[i * n + p] * col[p];
            }
            col[i] = v / l[i * n + i];
            sum += col[i] * col[i];
        }
    }
    sum
}

/// `|v|² / max |v_i|²` below which [`PseudoInverseSolver`]'s fast path sets a row or column
/// aside as zero but for rounding (then checks it lies within the rank tolerance of the others).
const SMALL_VECTOR2: f64 = 1e-24;

/// How small a singular value may be before a pseudo-inverse treats it as zero.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Default,
    serde::Serialize,
    serde::Deserialize,
    schemars::JsonSchema,
)]
#[serde(rename_all = "kebab-case")]
pub enum RankTolerance {
    /// `max(rows, cols) · σ_max · ε`, the default of Octave's and numpy's `pinv`.
    #[default]
    Default,
    /// `σ ≤ rcond · σ_max` is zero.
    Relative(f64),
    /// `σ ≤ tol` is zero.
    Absolute(f64),
}

impl RankTolerance {
    /// The absolute threshold for a matrix of `rows × cols` with largest singular value `smax`.
    pub fn threshold(self, rows: usize, cols: usize, smax: f64) -> f64 {
        match self {
            RankTolerance::Default => rows.max(cols) as f64 * smax * f64::EPSILON,
            RankTolerance::Relative(r) => r * smax,
            RankTolerance::Absolute(t) => t,
        }
    }
}

/// Solves `x = A^# b` (minimum-norm least squares, or damped least squares) for matrices of one
/// fixed size, without allocating: every buffer is allocated once, here.
///
/// Two paths give the same answer:
/// - **fast** (well-conditioned `A`): the normal equations of the smaller side,
///   `x = Aᵀ (A Aᵀ + λ²I)⁻¹ b` for wide `A`, `x = (AᵀA + λ²I)⁻¹ Aᵀ b` for tall `A`, by Cholesky.
///   It is taken only when the Gram matrix's condition number, bounded above by
///   `trace(G) / λ_min` (`λ_min` by inverse iteration), is at most 10⁶ (so `κ(A) ≤ 10³` and the squaring costs at most ~10⁻¹⁰ relative
///   accuracy) and every singular value is clearly above the rank tolerance, so nothing would be
///   truncated. Rows (wide) or columns (tall) shorter than 10⁻¹² of the longest are set aside
///   first, and dropped (their entries of `x` zero) when they lie within the rank tolerance of
///   the span of the others, as the truncated SVD drops them: a hand Jacobian's zero columns
///   and rounding-zero rows are rank deficiency this path handles;
/// - **exact** otherwise: faer's SVD, with the rank tolerance applied to each singular value.
///
/// [`solve_svd`](Self::solve_svd) forces the SVD path.
pub struct PseudoInverseSolver {
    rows: usize,
    cols: usize,
    u: Mat<f64>,
    v: Mat<f64>,
    s: faer::Col<f64>,
    tmp: Vec<f64>,
    buf: faer::dyn_stack::MemBuffer,
    /// `k × k`, row-major.
    gram: Vec<f64>,
    /// For column `i` of the factor, one past the last row whose envelope reaches `i`.
    col_end: Vec<usize>,
    abuf: Vec<f64>,
    span: Vec<(usize, usize)>,
    /// Squared norm of each of the smaller side's vectors.
    norm2: Vec<f64>,
    /// The vectors the fast path set aside as zero but for rounding (shorter than 10⁻¹² of the
    /// longest).
    excluded: Vec<bool>,
    env: Vec<usize>,
    w: Vec<f64>,
    y: Vec<f64>,
    /// The eigenvector estimate of the Gram matrix's smallest eigenvalue, kept between calls.
    eig: Vec<f64>,
    /// [`generic_start`](Self::generic_start) of each index (a `sin` each: formed once).
    start: Vec<f64>,
    eig_warm: bool,
    /// The size of the groups the smaller side's vectors come in (0: none); see
    /// [`with_groups`](Self::with_groups).
    group: usize,
    /// Per column of a wide `A`: the group of the rows it touches ([`NO_GROUP`], or
    /// [`SHARED`] when it touches several).
    owner: Vec<usize>,
    /// The shared columns of the last grouped solve (sorted).
    shared: [usize; MAX_SHARED],
    /// Each group's `D_b + λ²I` (`group × group`, row-major), then its Cholesky factor.
    blk: Vec<f64>,
    /// `W` (the `s` shared columns, `rows × s`, row-major), then `Z = D⁻¹ W` beside it.
    wz: Vec<f64>,
    /// How many solves took the SVD path (for tests and diagnostics).
    pub svd_solves: usize,
    /// How many solves took the grouped (block-diagonal plus shared columns) path.
    pub grouped_solves: usize,
}

/// The most shared columns the grouped path of [`PseudoInverseSolver`] takes (a wrist's two,
/// with room for a few more); with more, the dense Gram path runs.
const MAX_SHARED: usize = 6;
const NO_GROUP: usize = usize::MAX;
const SHARED: usize = usize::MAX - 1;

impl PseudoInverseSolver {
    /// A solver for `rows × cols` matrices.
    pub fn new(rows: usize, cols: usize) -> Self {
        let k = rows.min(cols);
        let req = faer::linalg::svd::svd_scratch::<f64>(
            rows,
            cols,
            faer::linalg::svd::ComputeSvdVectors::Thin,
            faer::linalg::svd::ComputeSvdVectors::Thin,
            faer::Par::Seq,
            Default::default(),
        );
        Self {
            rows,
            cols,
            u: Mat::zeros(rows, k),
            v: Mat::zeros(cols, k),
            s: faer::Col::zeros(k),
            tmp: vec![0.0; k],
            buf: faer::dyn_stack::MemBuffer::new(req),
            gram: vec![0.0; k * k],
            col_end: vec![0; k],
            abuf: vec![0.0; rows * cols],
            span: vec![(0, 0); k],
            norm2: vec![0.0; k],
            excluded: vec![false; k],
            env: vec![0; k],
            w: vec![0.0; k],
            y: vec![0.0; k],
            eig: (0..k).map(Self::generic_start).collect(),
            start: (0..k).map(Self::generic_start).collect(),
            eig_warm: false,
            group: 0,
            owner: vec![NO_GROUP; cols],
            shared: [0; MAX_SHARED],
            blk: Vec::new(),
            wz: Vec::new(),
            svd_solves: 0,
            grouped_solves: 0,
        }
    }

    /// Declares that a wide `A`'s rows come in groups of `size` consecutive rows (a reference
    /// point's `x, y, z`: `size = 3`), so that the grouped path may apply: when every column
    /// but a few (at most six: a wrist's) touches the rows of one group only, `G = A Aᵀ` is
    /// `D + W Wᵀ`, `D` block diagonal (one `size × size` block per group, from the columns
    /// that touch that group only) and `W` the shared columns. Then
    /// `G⁻¹ b = D⁻¹ b − Z (I + Wᵀ Z)⁻¹ Wᵀ D⁻¹ b` with `Z = D⁻¹ W` (Sherman–Morrison–Woodbury;
    /// Golub and Van Loan, *Matrix Computations*, 4th ed., §2.1.4) costs the blocks'
    /// factorisations and a `s × s` one, where the dense path factors the full `rows × rows`
    /// `G`, and `λ_min(G) ≥ λ_min(D) ≥ min_b 1 / trace(D_b⁻¹)` (`W Wᵀ` is positive
    /// semidefinite) certifies the conditioning without inverse iteration. Where the bound does
    /// not pass the conditioning test (a group whose own columns leave it rank deficient, which
    /// the shared columns fill in), the dense path runs as without groups: the answer is the
    /// same either way, to rounding. Tall matrices, and wide ones whose rows are not a multiple
    /// of `size`, ignore it.
    pub fn with_groups(mut self, size: usize) -> Self {
        let k = self.rows.min(self.cols);
        if size > 0 && self.rows <= self.cols && self.rows % size == 0 {
            self.group = size;
            self.blk = vec![0.0; k * size];
            self.wz = vec![0.0; 2 * k * MAX_SHARED];
        }
        self
    }

    /// The fast path; `None` when it does not apply (then nothing useful was written).
    fn solve_normal(
        &mut self,
        a: faer::MatRef<'_, f64>,
        b: &[f64],
        x: &mut [f64],
        tol: RankTolerance,
        damping: f64,
    ) -> Option<usize> {
        let (m, n) = (self.rows, self.cols);
        let wide = m <= n;
        let k = m.min(n);
        if k == 0 {
            return None;
        }
        let l2 = damping * damping;
        // The smaller side's vectors, contiguous: rows of a wide A, columns of a tall one, with
        // the span of each one's nonzeros (hand Jacobians are block-sparse: a fingertip's rows
        // are zero outside its finger's joints).
        let len = if wide { n } else { m };
        // copy column by column (contiguous in faer's column-major storage)
        for c in 0..n {
            match a.col(c).try_as_col_major() {
                Some(col) if wide => {
                    for (r, v) in col.as_slice().iter().enumerate() {
                        self.abuf[r * len + c] = *v;
                    }
                }
                Some(col) => self.abuf[c * len..(c + 1) * len].copy_from_slice(col.as_slice()),
                None => {
                    for r in 0..m {
                        let at = if wide { r * len + c } else { c * len + r };
                        self.abuf[at] = a[(r, c)];
                    }
                }
            }
        }
        let mut vmax2 = 0.0f64;
        for i in 0..k {
            let v = &self.abuf[i * len..(i + 1) * len];
            let first = v.iter().position(|x| *x != 0.0).unwrap_or(len);
            let last = v
                .iter()
                .rposition(|x| *x != 0.0)
                .map(|t| t + 1)
                .unwrap_or(first);
            self.span[i] = (first, last);
            self.norm2[i] = dot(&v[first..last], &v[first..last]);
            vmax2 = vmax2.max(self.norm2[i]);
        }
        // Vectors that are zero but for rounding are left out of G and checked afterwards: those
        // within the rank tolerance of the span of the others are below the tolerance the SVD
        // path applies (each row or column norm is at most σ_max, so `cut` is at most that
        // path's threshold), and are dropped as the truncated SVD drops them; their entries of
        // x are zero. This keeps rank-deficient hand Jacobians on this path: a planar finger's
        // out-of-plane row is zero up to rounding and parallel to an in-plane row (ModHa), a
        // joint that does not move its fingertip gives a zero column (Barrett).
        let vmax = vmax2.sqrt();
        let cut = tol
            .threshold(m, n, vmax)
            .min(RankTolerance::Default.threshold(m, n, vmax));
        let mut kept = 0;
        let mut small = 0;
        for i in 0..k {
            // Dropping a vector this short moves x by at most about |v|/σ_min relative to |x|
            // (below 1e-9 for κ(A) up to 10³, which the conditioning test below requires).
            self.excluded[i] = !(self.norm2[i] > SMALL_VECTOR2 * vmax2);
            if self.excluded[i] {
                small += (self.norm2[i].sqrt() > cut) as usize;
            } else {
                kept += 1;
            }
        }
        if kept == 0 {
            return None;
        }
        // G = A Aᵀ (wide) or Aᵀ A (tall), plus λ² I, over overlapping spans only. Only the lower
        // triangle is kept (nothing below reads the upper one), and the envelope of each row (its
        // first nonzero) is noted on the way. A left-out vector's row of G is e_i (its
        // components stay zero in every solve below).
        let mut trace = 0.0;
        for i in 0..k {
            let (fi, li) = self.span[i];
            self.env[i] = i;
            for j in 0..i {
                let (fj, lj) = self.span[j];
                let (lo, hi) = (fi.max(fj), li.min(lj));
                let v = if lo < hi && !self.excluded[i] && !self.excluded[j] {
                    dot(
                        &self.abuf[i * len + lo..i * len + hi],
                        &self.abuf[j * len + lo..j * len + hi],
                    )
                } else {
                    0.0
                };
                if v != 0.0 && self.env[i] == i {
                    self.env[i] = j;
                }
                self.gram[i * k + j] = v;
            }
            self.gram[i * k + i] = if self.excluded[i] {
                1.0
            } else {
                trace += self.norm2[i] + l2;
                self.norm2[i] + l2
            };
        }
        self.factor_and_solve(b, x, tol, l2, trace, (kept, small, cut), None)
    }

    /// `x = (AᵀA + λ²I)⁻¹ w` for a tall `a` (`rows ≥ cols`) whose Gram matrix `G = AᵀA`
    /// (`gram`, `cols × cols`, row-major; the lower triangle is read) and `w = Aᵀ b` (`atb`) the
    /// caller formed in closed form, with [`solve`](Self::solve)'s checks; where they fail, the
    /// SVD of `a` as there. For structured `A` whose Gram matrix costs far less than `m n²`.
    #[allow(clippy::too_many_arguments)]
    pub fn solve_tall_with_gram(
        &mut self,
        a: faer::MatRef<'_, f64>,
        b: &[f64],
        gram: &[f64],
        atb: &[f64],
        x: &mut [f64],
        tol: RankTolerance,
        damping: f64,
    ) -> Option<usize> {
        let k = self.cols;
        debug_assert!(self.rows >= k && gram.len() == k * k && atb.len() == k);
        let l2 = damping * damping;
        // Seven unknowns (the sphere motion of Eq. 6): a dense factorisation unrolled, the
        // conditioning certified by λ_min ≥ 1 / trace(G⁻¹) (no inverse iteration); where that
        // bound is too loose to pass, the general path below decides.
        if k == 7 {
            if let Some(r) = self.solve_dense_gram::<7>(gram, atb, x, tol, l2) {
                return Some(r);
            }
        }
        let mut trace = 0.0;
        for i in 0..k {
            self.excluded[i] = false;
            self.env[i] = (0..i).find(|&j| gram[i * k + j] != 0.0).unwrap_or(i);
            self.gram[i * k..i * k + i].copy_from_slice(&gram[i * k..i * k + i]);
            self.gram[i * k + i] = gram[i * k + i] + l2;
            trace += gram[i * k + i] + l2;
        }
        if k > 0 {
            if let Some(r) = self.factor_and_solve(b, x, tol, l2, trace, (k, 0, 0.0), Some(atb)) {
                return Some(r);
            }
        }
        self.solve_svd(a, b, x, tol, damping)
    }

    /// The fast paths' conditioning test on `G + λ²I`, from an upper bound `lmax` on its
    /// largest eigenvalue and an estimate or lower bound `lmin` of its smallest: `κ ≤ 10⁶`
    /// (so `κ(A) ≤ 10³`), and the smallest singular value of `A` clearly above the rank
    /// tolerance, so that the SVD would truncate nothing.
    fn certified(
        (rows, cols): (usize, usize),
        lmax: f64,
        lmin: f64,
        l2: f64,
        tol: RankTolerance,
    ) -> bool {
        let smax = (lmax - l2).max(0.0).sqrt();
        let smin = (lmin - l2).max(0.0).sqrt();
        lmin >= 1e-6 * lmax && smin > 2.0 * tol.threshold(rows, cols, smax)
    }

    /// `x = (G + λ²I)⁻¹ w` for a tall `A` with `K` columns whose `G = AᵀA` (row-major, the lower
    /// triangle read) and `w = Aᵀ b` are given: Cholesky, then the conditioning test of the
    /// general path on the bound `λ_min ≥ 1 / trace((G + λ²I)⁻¹) = 1 / ‖L⁻¹‖²_F`; `None` when
    /// the factorisation or the test fails.
    fn solve_dense_gram<const K: usize>(
        &mut self,
        gram: &[f64],
        atb: &[f64],
        x: &mut [f64],
        tol: RankTolerance,
        l2: f64,
    ) -> Option<usize> {
        let mut l = [[0.0; K]; K];
        let mut trace = 0.0;
        for i in 0..K {
            l[i][..i].copy_from_slice(&gram[i * K..i * K + i]);
            l[i][i] = gram[i * K + i] + l2;
            trace += l[i][i];
        }
        let l = l.as_flattened_mut();
        if !(trace > 0.0 && trace.is_finite()) || !cholesky_in_place(l, K) {
            return None;
        }
        let lmin = 1.0 / inverse_trace_of_factor(l, K);
        if !Self::certified((self.rows, K), trace, lmin, l2, tol) {
            return None;
        }
        let mut y = [0.0; K];
        y.copy_from_slice(&atb[..K]);
        cholesky_solve_many(l, K, &mut y, 1);
        if !y.iter().all(|v| v.is_finite()) {
            return None;
        }
        x[..K].copy_from_slice(&y);
        Some(K)
    }

    /// The fast path after `G + λ²I` (lower triangle), its envelope, the set-aside vectors and
    /// `trace` are in place: conditioning, Cholesky, the set-aside vectors' check, the solve.
    /// The tuple is (vectors kept, vectors set aside but longer than `cut`, `cut`); `atb`, where
    /// given, is the tall case's `Aᵀ b` (else formed from the copy of `A`).
    #[allow(clippy::too_many_arguments)]
    fn factor_and_solve(
        &mut self,
        b: &[f64],
        x: &mut [f64],
        tol: RankTolerance,
        l2: f64,
        trace: f64,
        (kept, small, cut): (usize, usize, f64),
        atb: Option<&[f64]>,
    ) -> Option<usize> {
        let (m, n) = (self.rows, self.cols);
        let wide = m <= n;
        let k = m.min(n);
        let len = if wide { n } else { m };
        // trace(G) ≥ λ_max: an upper bound keeps the conditioning test on the safe side.
        let lmax = trace;
        if !(lmax > 0.0 && lmax.is_finite()) {
            return None;
        }
        // The envelope of G: row i is zero left of `env[i]`; Cholesky keeps it, so every loop
        // below starts there. Column j of the factor ends after the last row reaching it.
        for j in 0..k {
            self.col_end[j] = j + 1;
        }
        for p in 0..k {
            for j in self.env[p]..p {
                self.col_end[j] = self.col_end[j].max(p + 1);
            }
        }
        // Cholesky in place (lower triangle of `gram` becomes L)
        for j in 0..k {
            let ej = self.env[j];
            let mut d = self.gram[j * k + j];
            for p in ej..j {
                d -= self.gram[j * k + p] * self.gram[j * k + p];
            }
            if !(d > 1e-6 * lmax) && !self.excluded[j] {
                return None;
            }
            let d = d.sqrt();
            self.gram[j * k + j] = d;
            // Rows outside the envelope hold zeros already (G is zero there, and Cholesky
            // creates no fill outside the envelope).
            for i in j + 1..self.col_end[j] {
                let ei = self.env[i];
                if ei > j {
                    continue;
                }
                let mut v = self.gram[i * k + j];
                for p in ei.max(ej)..j {
                    v -= self.gram[i * k + p] * self.gram[j * k + p];
                }
                self.gram[i * k + j] = v / d;
            }
        }
        // A short vector is dropped only when it lies within `cut` of the span of the kept
        // ones: its distance² there is |v_j|² − |L⁻¹ g_j|², g_j its products with the kept
        // vectors (exact enough: every term is as small as v_j).
        if small > 0 {
            for j in 0..k {
                if !self.excluded[j] || !(self.norm2[j].sqrt() > cut) {
                    continue;
                }
                let (fj, lj) = self.span[j];
                for i in 0..k {
                    let (fi, li) = self.span[i];
                    let (lo, hi) = (fi.max(fj), li.min(lj));
                    self.w[i] = if lo < hi && !self.excluded[i] {
                        dot(
                            &self.abuf[i * len + lo..i * len + hi],
                            &self.abuf[j * len + lo..j * len + hi],
                        )
                    } else {
                        0.0
                    };
                }
                self.forward_sweep_w_into_y();
                // With damping, L is the factor of G + λ²I and d2 overestimates the distance²:
                // on the safe side (a damped solve with such a vector may go to the SVD).
                let d2 = self.norm2[j] - dot(&self.y, &self.y);
                if d2 > cut * cut {
                    return None;
                }
            }
        }
        // λ_min by inverse iteration, from the last call's eigenvector estimate (consecutive
        // control steps see nearly the same matrix, so two iterations from there are closer to
        // λ_min than four from a fixed vector; the first call starts from a fixed generic one).
        // Left-out components are zero, so the iteration sees the kept block of G only.
        for i in 0..k {
            self.y[i] = if self.excluded[i] { 0.0 } else { self.eig[i] };
        }
        let mut lmin = f64::INFINITY;
        for _ in 0..if self.eig_warm { 2 } else { 4 } {
            let norm = dot(&self.y, &self.y).sqrt();
            for i in 0..k {
                self.w[i] = self.y[i] / norm;
            }
            self.chol_solve_w_into_y();
            let g = dot(&self.y, &self.y).sqrt();
            lmin = 1.0 / g;
        }
        if lmin.is_finite() {
            // Keep 1 % of the generic start in: on a block-diagonal Gram matrix the other blocks'
            // components would otherwise decay step after step into subnormal numbers, whose
            // arithmetic is ~100x slower (seen: the DLR/HIT II step went from 5 to 9 µs).
            let norm = dot(&self.y, &self.y).sqrt();
            for i in 0..k {
                self.eig[i] = self.y[i] / norm + 0.01 * self.start[i];
            }
            self.eig_warm = true;
        }
        if !Self::certified((m, n), lmax, lmin, l2, tol) {
            return None;
        }
        if wide {
            // y = G⁻¹ b, then x = Aᵀ y over each row's span
            for i in 0..k {
                self.w[i] = if self.excluded[i] { 0.0 } else { b[i] };
            }
            self.chol_solve_w_into_y();
            x.fill(0.0);
            for i in (0..k).filter(|i| !self.excluded[*i]) {
                let (f, l) = self.span[i];
                let yi = self.y[i];
                for (xc, av) in x[f..l].iter_mut().zip(&self.abuf[i * len + f..i * len + l]) {
                    *xc += av * yi;
                }
            }
        } else {
            // w = Aᵀ b over each column's span, then x = G⁻¹ w
            match atb {
                Some(w) => self.w.copy_from_slice(w),
                None => {
                    for i in 0..k {
                        let (f, l) = if self.excluded[i] {
                            (0, 0)
                        } else {
                            self.span[i]
                        };
                        self.w[i] = dot(&self.abuf[i * len + f..i * len + l], &b[f..l]);
                    }
                }
            }
            self.chol_solve_w_into_y();
            for i in 0..k {
                x[i] = if self.excluded[i] { 0.0 } else { self.y[i] };
            }
        }
        Some(kept)
    }

    /// The grouped path of [`with_groups`](Self::with_groups), on `A`'s columns as they are
    /// (column-major: each local column adds its group's outer product to `D`); `None` when
    /// the structure is not there or the bound does not certify the conditioning (then the
    /// dense path runs, and decides as without groups).
    fn solve_grouped(
        &mut self,
        a: faer::MatRef<'_, f64>,
        b: &[f64],
        x: &mut [f64],
        tol: RankTolerance,
        l2: f64,
    ) -> Option<usize> {
        // Groups of three (a point's coordinates) get their own instance, in which the small
        // factorisations and solves unroll.
        match self.group {
            3 => self.solve_grouped_by::<3>(a, b, x, tol, l2),
            _ => self.solve_grouped_by::<0>(a, b, x, tol, l2),
        }
    }

    /// [`solve_grouped`](Self::solve_grouped) for groups of `G` rows (`G = 0`: of
    /// [`with_groups`](Self::with_groups)'s size, known at run time).
    #[inline(always)]
    fn solve_grouped_by<const G: usize>(
        &mut self,
        a: faer::MatRef<'_, f64>,
        b: &[f64],
        x: &mut [f64],
        tol: RankTolerance,
        l2: f64,
    ) -> Option<usize> {
        let (m, n) = (self.rows, self.cols);
        let g = if G > 0 { G } else { self.group };
        let blk = &mut self.blk[..m * g];
        blk.fill(0.0);
        // Each column's group (its first and last nonzero rows in one group) or shared; the
        // local ones' outer products summed into their group's block.
        let mut s = 0;
        let mut trace = m as f64 * l2;
        for c in 0..n {
            let col = a.col(c).try_as_col_major()?.as_slice();
            let Some(first) = col.iter().position(|v| *v != 0.0) else {
                self.owner[c] = NO_GROUP;
                continue;
            };
            let last = col.iter().rposition(|v| *v != 0.0).unwrap_or(first);
            trace += dot(&col[first..=last], &col[first..=last]);
            let gi = first / g;
            if gi == last / g {
                self.owner[c] = gi;
                let v = &col[gi * g..(gi + 1) * g];
                let d = &mut blk[gi * g * g..(gi + 1) * g * g];
                for p in 0..g {
                    for q in 0..=p {
                        d[p * g + q] += v[p] * v[q];
                    }
                }
            } else {
                if s == MAX_SHARED {
                    return None;
                }
                self.owner[c] = SHARED;
                self.shared[s] = c;
                s += 1;
            }
        }
        // D_b + λ²I factored by Cholesky; λ_min(D_b) ≥ 1 / trace(D_b⁻¹) = 1 / ‖L_b⁻¹‖²_F.
        let mut lmin = f64::INFINITY;
        for d in blk.chunks_exact_mut(g * g) {
            for p in 0..g {
                d[p * g + p] += l2;
            }
            if !cholesky_in_place(d, g) {
                return None;
            }
            lmin = lmin.min(1.0 / inverse_trace_of_factor(d, g));
        }
        // The dense path's conditioning test, on the bound (trace(G) ≥ λ_max).
        if !(trace > 0.0 && trace.is_finite()) || !Self::certified((m, n), trace, lmin, l2, tol) {
            return None;
        }
        // y = D⁻¹ b
        let y = &mut self.y[..m];
        y.copy_from_slice(&b[..m]);
        for (d, yb) in blk.chunks_exact(g * g).zip(y.chunks_exact_mut(g)) {
            cholesky_solve_many(d, g, yb, 1);
        }
        if s > 0 {
            // W (the shared columns) and Z = D⁻¹ W, row-major m × s each; S = I + Wᵀ Z; then
            // y ← y − Z S⁻¹ Wᵀ y.
            let (w, z) = self.wz.split_at_mut(m * MAX_SHARED);
            let (w, z) = (&mut w[..m * s], &mut z[..m * s]);
            for (t, &c) in self.shared[..s].iter().enumerate() {
                for (i, v) in a.col(c).try_as_col_major()?.as_slice().iter().enumerate() {
                    w[i * s + t] = *v;
                }
            }
            z.copy_from_slice(w);
            for (d, zb) in blk.chunks_exact(g * g).zip(z.chunks_exact_mut(g * s)) {
                cholesky_solve_many(d, g, zb, s);
            }
            let mut sm = [0.0; MAX_SHARED * MAX_SHARED];
            let mut t = [0.0; MAX_SHARED];
            for i in 0..m {
                for p in 0..s {
                    t[p] += w[i * s + p] * y[i];
                    for q in 0..=p {
                        sm[p * s + q] += w[i * s + p] * z[i * s + q];
                    }
                }
            }
            for p in 0..s {
                sm[p * s + p] += 1.0;
            }
            if !cholesky_in_place(&mut sm[..s * s], s) {
                return None;
            }
            cholesky_solve_many(&sm[..s * s], s, &mut t[..s], 1);
            for (yi, zi) in y.iter_mut().zip(z.chunks_exact(s)) {
                *yi -= dot(zi, &t[..s]);
            }
        }
        if !y.iter().all(|v| v.is_finite()) {
            return None;
        }
        // x = Aᵀ y, each local column against its group's rows only.
        for (c, xc) in x[..n].iter_mut().enumerate() {
            let col = a.col(c).try_as_col_major()?.as_slice();
            *xc = match self.owner[c] {
                NO_GROUP => 0.0,
                SHARED => dot(col, y),
                gi => col[gi * g..(gi + 1) * g]
                    .iter()
                    .zip(&y[gi * g..(gi + 1) * g])
                    .map(|(c, v)| c * v)
                    .sum(),
            };
        }
        self.grouped_solves += 1;
        Some(m)
    }

    /// The start of inverse iteration when nothing better is known: all components positive and
    /// unequal, so no eigenvector is orthogonal to it by symmetry.
    fn generic_start(i: usize) -> f64 {
        (1.7 * (i + 7) as f64 + 0.3).sin() + 1.1
    }

    /// `y = L⁻¹ w` with the factor in `gram`'s lower triangle.
    fn forward_sweep_w_into_y(&mut self) {
        let k = self.w.len();
        for i in 0..k {
            let mut v = self.w[i];
            for p in self.env[i]..i {
                v -= self.gram[i * k + p] * self.y[p];
            }
            self.y[i] = v / self.gram[i * k + i];
        }
    }

    /// `y = (L Lᵀ)⁻¹ w` with the factor in `gram`'s lower triangle.
    fn chol_solve_w_into_y(&mut self) {
        let k = self.w.len();
        self.forward_sweep_w_into_y();
        for i in (0..k).rev() {
            let mut v = self.y[i];
            for p in i + 1..self.col_end[i] {
                if self.env[p] <= i {
                    v -= self.gram[p * k + i] * self.y[p];
                }
            }
            self.y[i] = v / self.gram[i * k + i];
        }
    }

    /// Like [`solve`](Self::solve), always through the SVD.
    pub fn solve_svd(
        &mut self,
        a: faer::MatRef<'_, f64>,
        b: &[f64],
        x: &mut [f64],
        tol: RankTolerance,
        damping: f64,
    ) -> Option<usize> {
        self.svd_solves += 1;
        if self.factor(a).is_none() {
            x.fill(0.0);
            return None;
        }
        Some(self.apply(b, x, tol, damping))
    }

    pub fn shape(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }

    /// Factorises `a`, then writes `x = V diag(f(σ)) Uᵀ b` with `f(σ) = 1/σ` above the tolerance
    /// (or `σ/(σ² + λ²)` with damping `λ > 0`) and 0 below it. Returns the rank kept, or `None` if
    /// the SVD failed (then `x` is zero).
    pub fn solve(
        &mut self,
        a: faer::MatRef<'_, f64>,
        b: &[f64],
        x: &mut [f64],
        tol: RankTolerance,
        damping: f64,
    ) -> Option<usize> {
        if self.group > 0 {
            if let Some(r) = self.solve_grouped(a, b, x, tol, damping * damping) {
                return Some(r);
            }
        }
        if let Some(r) = self.solve_normal(a, b, x, tol, damping) {
            return Some(r);
        }
        self.solve_svd(a, b, x, tol, damping)
    }

    /// Factorises `a` (`rows × cols`). `None` if the SVD failed.
    pub fn factor(&mut self, a: faer::MatRef<'_, f64>) -> Option<()> {
        debug_assert_eq!((a.nrows(), a.ncols()), (self.rows, self.cols));
        if self.rows == 0 || self.cols == 0 {
            return Some(());
        }
        let stack = faer::dyn_stack::MemStack::new(&mut self.buf);
        faer::linalg::svd::svd(
            a,
            self.s.as_diagonal_mut(),
            Some(self.u.as_mut()),
            Some(self.v.as_mut()),
            faer::Par::Seq,
            stack,
            Default::default(),
        )
        .ok()
    }

    /// Applies the pseudo-inverse of the last factorised matrix to `b`.
    pub fn apply(&mut self, b: &[f64], x: &mut [f64], tol: RankTolerance, damping: f64) -> usize {
        let k = self.s.nrows();
        let smax = (0..k).map(|i| self.s[i]).fold(0.0, f64::max);
        let thr = tol.threshold(self.rows, self.cols, smax);
        let mut rank = 0;
        for i in 0..k {
            let si = self.s[i];
            let f = if si <= thr {
                0.0
            } else if damping > 0.0 {
                si / (si * si + damping * damping)
            } else {
                1.0 / si
            };
            rank += (si > thr) as usize;
            let mut d = 0.0;
            for (r, bv) in b.iter().enumerate() {
                d += self.u[(r, i)] * bv;
            }
            self.tmp[i] = d * f;
        }
        for (c, xc) in x.iter_mut().enumerate() {
            let mut v = 0.0;
            for i in 0..k {
                v += self.v[(c, i)] * self.tmp[i];
            }
            *xc = v;
        }
        rank
    }

    /// The singular values of the last factorised matrix, largest first.
    pub fn singular_values(&self) -> impl Iterator<Item = f64> + '_ {
        (0..self.s.nrows()).map(|i| self.s[i])
    }
}

#[cfg(test)]
mod solver_tests {
    use super::*;

    /// `got` and `want` agree to 1e-10 (relative, with an absolute floor of 1e-10).
    fn assert_agree(got: &[f64], want: &[f64], what: &str) {
        for (p, q) in got.iter().zip(want) {
            assert!(
                (p - q).abs() < 1e-10 * (1.0 + q.abs()),
                "{what}: {p} vs {q}"
            );
        }
    }

    #[test]
    fn fast_and_svd_paths_agree_on_well_conditioned_matrices() {
        for (m, n) in [(4, 6), (6, 4), (5, 5), (15, 20), (15, 7)] {
            let a = Mat::from_fn(m, n, |r, c| {
                (0.37 * (r * n + c) as f64).sin() + if r == c { 2.0 } else { 0.0 }
            });
            let b: Vec<f64> = (0..m).map(|i| (i as f64).cos()).collect();
            for damping in [0.0, 0.05] {
                let mut s = PseudoInverseSolver::new(m, n);
                let (mut x1, mut x2) = (vec![0.0; n], vec![0.0; n]);
                s.solve(a.as_ref(), &b, &mut x1, RankTolerance::Default, damping)
                    .unwrap();
                assert_eq!(s.svd_solves, 0, "{m}x{n}: the fast path applies");
                s.solve_svd(a.as_ref(), &b, &mut x2, RankTolerance::Default, damping)
                    .unwrap();
                assert_agree(&x1, &x2, &format!("{m}x{n} λ={damping}"));
            }
        }
    }

    #[test]
    fn block_sparse_matrices_take_the_fast_path_and_agree() {
        // three "fingers" of 3 rows × 4 joints each, plus a shared "wrist" column
        let a = Mat::from_fn(9, 13, |r, c| {
            let f = r / 3;
            if c == 0 || (c >= 1 + 4 * f && c < 5 + 4 * f) {
                (0.7 * (r * 13 + c) as f64).sin() + if c == 1 + 4 * f + r % 3 { 1.5 } else { 0.0 }
            } else {
                0.0
            }
        });
        let b: Vec<f64> = (0..9).map(|i| 0.3 * i as f64 - 1.0).collect();
        let mut s = PseudoInverseSolver::new(9, 13);
        let (mut x1, mut x2) = (vec![0.0; 13], vec![0.0; 13]);
        s.solve(a.as_ref(), &b, &mut x1, RankTolerance::Default, 0.0)
            .unwrap();
        assert_eq!(s.svd_solves, 0);
        s.solve_svd(a.as_ref(), &b, &mut x2, RankTolerance::Default, 0.0)
            .unwrap();
        for (p, q) in x1.iter().zip(&x2) {
            assert!((p - q).abs() < 1e-10 * (1.0 + q.abs()), "{p} vs {q}");
        }
    }

    /// A wristed hand's Jacobian (Shadow's shape: five fingertips, 15 × 24, two wrist columns
    /// touching every row): the grouped path (blocks plus a rank-2 update) takes it and agrees
    /// with the SVD, damped and not. A finger whose own joints leave its block singular (two
    /// joints for three rows, which the wrist fills in), or more shared columns than the
    /// path takes, go to the dense path, which agrees too.
    #[test]
    fn grouped_rows_with_shared_columns_take_the_grouped_path_and_agree() {
        let (m, n) = (15, 24);
        let finger_cols = |f: usize| 2 + 4 * f..if f == 4 { 24 } else { 6 + 4 * f };
        let jac = |local_rank_deficient: bool, extra_shared: usize| {
            Mat::from_fn(m, n, |r, c| {
                let f = r / 3;
                let v = (0.37 * (r * n + c) as f64).sin() + 0.2;
                if c < 2 || (c < 2 + extra_shared && c != 2 + 4 * f) {
                    v
                } else if finger_cols(f).contains(&c) {
                    if local_rank_deficient && f == 1 && c > 7 {
                        0.0
                    } else {
                        v + if c - finger_cols(f).start == r % 3 {
                            1.0
                        } else {
                            0.0
                        }
                    }
                } else {
                    0.0
                }
            })
        };
        let b: Vec<f64> = (0..m).map(|i| (0.7 * i as f64).cos()).collect();
        for (deficient, extra, grouped) in [(false, 0, true), (true, 0, false), (false, 6, false)] {
            let a = jac(deficient, extra);
            for damping in [0.0, 0.05] {
                let mut s = PseudoInverseSolver::new(m, n).with_groups(3);
                let (mut x1, mut x2) = (vec![0.0; n], vec![0.0; n]);
                s.solve(a.as_ref(), &b, &mut x1, RankTolerance::Default, damping)
                    .unwrap();
                assert_eq!(
                    (s.grouped_solves, s.svd_solves),
                    (usize::from(grouped), 0),
                    "deficient {deficient}, {extra} more shared, λ={damping}"
                );
                s.solve_svd(a.as_ref(), &b, &mut x2, RankTolerance::Default, damping)
                    .unwrap();
                assert_agree(&x1, &x2, &format!("deficient {deficient}, λ={damping}"));
            }
        }
    }

    /// The seven-unknown dense path of `solve_tall_with_gram` (Eq. 6's sphere motion) against
    /// the SVD, damped and not, and a singular Gram matrix (a repeated column), which it hands
    /// on to the SVD.
    #[test]
    fn seven_column_gram_solves_agree_with_the_svd() {
        for repeated in [false, true] {
            let a = Mat::from_fn(15, 7, |r, c| {
                let c = if repeated && c == 6 { 5 } else { c };
                (0.61 * (r * 7 + c) as f64).sin() + if r == c { 1.0 } else { 0.0 }
            });
            let b: Vec<f64> = (0..15).map(|i| (0.3 * i as f64).cos()).collect();
            let mut gram = [0.0; 49];
            let mut atb = [0.0; 7];
            for i in 0..7 {
                atb[i] = (0..15).map(|r| a[(r, i)] * b[r]).sum();
                for j in 0..7 {
                    gram[i * 7 + j] = (0..15).map(|r| a[(r, i)] * a[(r, j)]).sum();
                }
            }
            for damping in [0.0, 0.05] {
                let mut s = PseudoInverseSolver::new(15, 7);
                let (mut x1, mut x2) = ([0.0; 7], [0.0; 7]);
                let tol = RankTolerance::Default;
                s.solve_tall_with_gram(a.as_ref(), &b, &gram, &atb, &mut x1, tol, damping)
                    .unwrap();
                let undamped_singular = repeated && damping == 0.0;
                assert_eq!(s.svd_solves, usize::from(undamped_singular));
                s.solve_svd(a.as_ref(), &b, &mut x2, tol, damping).unwrap();
                assert_agree(&x1, &x2, "seven unknowns");
            }
        }
    }

    /// ModHa's and Barrett's Jacobians: rows zero but for rounding and parallel to another row
    /// (a planar finger seen from a frame tilted by 1e-12 rad), and columns of zeros (joints that
    /// do not move their fingertip). Both take the fast path and agree with the truncated SVD;
    /// a short row that is *not* in the span of the others goes to the SVD, which keeps it.
    #[test]
    fn rounding_zero_rows_and_zero_columns_take_the_fast_path_and_agree() {
        let finger = |f: usize, r: usize, c: usize| -> f64 {
            let row = [
                [-0.0868, -0.0599, -0.0219],
                [0.0, 0.0, 0.0],
                [-0.0049, 0.0219, 0.0219],
            ];
            let v = if r == 1 {
                1.4e-12 * row[2][c]
            } else {
                row[r][c]
            };
            v * (1.0 + 0.1 * f as f64)
        };
        let wide = Mat::from_fn(9, 9, |r, c| {
            if r / 3 == c / 3 {
                finger(r / 3, r % 3, c % 3)
            } else {
                0.0
            }
        });
        // tall: three fingertips of three rows, a zero column in each finger's block
        let tall = Mat::from_fn(9, 8, |r, c| {
            let f = r / 3;
            if c == 3 * f || c == 3 * f + 1 {
                (0.7 * (r * 8 + c) as f64).sin() + if c == 3 * f + r % 2 { 1.5 } else { 0.0 }
            } else {
                0.0
            }
        });
        for (a, rank) in [(&wide, 6), (&tall, 6)] {
            let (m, n) = (a.nrows(), a.ncols());
            let b: Vec<f64> = (0..m).map(|i| 0.3 * i as f64 - 1.0).collect();
            for damping in [0.0, 0.01] {
                let mut s = PseudoInverseSolver::new(m, n);
                let (mut x1, mut x2) = (vec![0.0; n], vec![0.0; n]);
                let r1 = s.solve(a.as_ref(), &b, &mut x1, RankTolerance::Default, damping);
                // (the distance test runs on G + λ²I, so with damping the wide case's parallel
                // row goes to the SVD; the zero columns need no test)
                let fast = damping == 0.0 || n < m;
                assert_eq!(
                    s.svd_solves, !fast as usize,
                    "{m}x{n} λ={damping}: which path"
                );
                let r2 = s.solve_svd(a.as_ref(), &b, &mut x2, RankTolerance::Default, damping);
                assert_eq!((r1, r2), (Some(rank), Some(rank)));
                assert_agree(&x1, &x2, &format!("{m}x{n} λ={damping}"));
            }
        }
        // a short row off the span of the others is a real (tiny) singular value: kept, by the SVD
        let mut off = wide.clone();
        off[(1, 0)] = 3e-14;
        let b: Vec<f64> = (0..9).map(|i| 0.3 * i as f64 - 1.0).collect();
        let mut s = PseudoInverseSolver::new(9, 9);
        let mut x = vec![0.0; 9];
        let r = s.solve(off.as_ref(), &b, &mut x, RankTolerance::Default, 0.0);
        assert_eq!((r, s.svd_solves), (Some(7), 1));
    }

    #[test]
    fn rank_deficient_and_truncating_cases_take_the_svd_path() {
        let a = Mat::from_fn(3, 4, |r, c| {
            [
                [1.0, 2.0, 0.0, 1.0],
                [2.0, 4.0, 0.0, 2.0],
                [0.0, 1.0, 1.0, 0.0],
            ][r][c]
        });
        let mut s = PseudoInverseSolver::new(3, 4);
        let mut x = vec![0.0; 4];
        assert_eq!(
            s.solve(
                a.as_ref(),
                &[1.0, 2.0, 1.0],
                &mut x,
                RankTolerance::Default,
                0.0
            ),
            Some(2)
        );
        assert_eq!(s.svd_solves, 1);
        // a relative tolerance that truncates a well-conditioned matrix's smallest value
        let d = Mat::from_fn(2, 2, |r, c| if r == c { [1.0, 0.05][r] } else { 0.0 });
        let mut s = PseudoInverseSolver::new(2, 2);
        let mut x = vec![0.0; 2];
        assert_eq!(
            s.solve(
                d.as_ref(),
                &[1.0, 1.0],
                &mut x,
                RankTolerance::Relative(0.1),
                0.0
            ),
            Some(1)
        );
        assert_eq!(x, vec![1.0, 0.0]);
    }

    #[test]
    fn solver_matches_the_allocating_pseudo_inverse() {
        let a = Mat::from_fn(4, 6, |r, c| {
            ((r * 7 + c * 3) % 5) as f64 - 2.0 + 0.1 * r as f64
        });
        let b = [1.0, -2.0, 0.5, 3.0];
        let (p, _) = pseudo_inverse(a.as_ref(), None, 0.0);
        let mut x = [0.0; 6];
        let mut s = PseudoInverseSolver::new(4, 6);
        s.solve(a.as_ref(), &b, &mut x, RankTolerance::Default, 0.0)
            .unwrap();
        for c in 0..6 {
            let want: f64 = (0..4).map(|r| p[(c, r)] * b[r]).sum();
            assert!((x[c] - want).abs() < 1e-12);
        }
    }
}

/// The rotation `R` that best carries vectors `a_i` onto `b_i` (Kabsch): from the correlation
/// `h = Σ a_i b_iᵀ` with SVD `h = U Σ Vᵀ`, `R = V diag(1, 1, det(V Uᵀ)) Uᵀ`, a proper rotation
/// even where the best orthogonal map would be a reflection.
pub fn kabsch_rotation(h: &nalgebra::Matrix3<f64>) -> nalgebra::Matrix3<f64> {
    use nalgebra::{Matrix3, Vector3};
    let svd = h.svd(true, true);
    let (u, vt) = (svd.u.unwrap_or_default(), svd.v_t.unwrap_or_default());
    let v = vt.transpose();
    let d = (v * u.transpose()).determinant().signum();
    v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose()
}

#[cfg(test)]
mod kabsch_tests {
    use nalgebra::{Matrix3, Rotation3, Vector3};

    #[test]
    fn kabsch_recovers_a_rotation_and_never_reflects() {
        let r = Rotation3::from_euler_angles(0.3, -1.1, 2.0);
        let a = [
            Vector3::new(1.0, 0.2, 0.0),
            Vector3::new(-0.3, 1.0, 0.5),
            Vector3::new(0.1, -0.4, 1.0),
        ];
        let h = a
            .iter()
            .fold(Matrix3::zeros(), |h, v| h + v * (r * v).transpose());
        assert!((super::kabsch_rotation(&h) - r.matrix()).abs().max() < 1e-12);
        // mirrored targets: the answer is still a rotation
        let m = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
        let h = a
            .iter()
            .fold(Matrix3::zeros(), |h, v| h + v * (m * v).transpose());
        assert!((super::kabsch_rotation(&h).determinant() - 1.0).abs() < 1e-12);
    }
}
