//! The output-regulation controller of §II-D (Eq. 6–8) on the continuous-time equivalent of the
//! identified model.
//!
//! - **Continuous time**: the exact inverse of the zero-order hold, `[A_c B_c; 0 0] =
//!   log([A B; 0 I]) / T` ([`to_continuous`]), the matrix logarithm by inverse scaling and
//!   squaring (Denman–Beavers square roots until `‖M − I‖₁ ≤ 1/2`, then a Padé approximant of
//!   `log(I + X)` in partial fractions, [`logm`]).
//! - **Pole placement** (MIMO, [`place`]): the Sylvester-equation method (Bhattacharyya and de
//!   Souza, 1982). For a real matrix `Λ` with the desired poles (a 2×2 block `[a b; −b a]` per
//!   pair `a ± jb`) and a parameter matrix `H` (m × n), solve `A X − X Λ = B H`; then
//!   `K = H X⁻¹` gives `A − B K = X Λ X⁻¹`, whose eigenvalues are the desired ones. `X` must be
//!   invertible, which holds generically when `(A, B)` is controllable and `A`, `Λ` share no
//!   eigenvalue; among a few seeded `H` the best-conditioned `X` (1-norm) is kept. The placed
//!   poles are checked before `K` is returned, by the Bauer–Fike bound on the Sylvester
//!   residual (no eigenvalue solver).
//! - **Input gain**: `G = −[C (A − B K)⁻¹ B]⁻¹` (Eq. 8), so `σ → σ_d` with zero steady-state
//!   error on the model.

use crate::small_lu;
use nalgebra::{DMatrix, DVector};

/// Why a controller cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    #[error("the matrix logarithm does not exist or did not converge: {0}")]
    Log(String),
    #[error("pole placement: {0}")]
    Place(String),
    #[error("the input gain G = -[C (A - B K)^-1 B]^-1 does not exist: {0}")]
    Gain(String),
}

fn norm1(m: &DMatrix<f64>) -> f64 {
    norm1_cols(m.as_slice(), m.nrows())
}

/// The 1-norm (largest column sum of magnitudes) of a column-major matrix with `rows` rows.
fn norm1_cols(v: &[f64], rows: usize) -> f64 {
    v.chunks_exact(rows)
        .map(|c| c.iter().map(|e| e.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// `a b` by plain column sweeps: at the controller's sizes (8 × 8 and smaller) a product through
/// nalgebra's general kernel spends more in packing and dispatch than in arithmetic.
fn mul(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    let (r, k, c) = (a.nrows(), a.ncols(), b.ncols());
    debug_assert_eq!(k, b.nrows());
    let mut out = DMatrix::zeros(r, c);
    let (av, bv) = (a.as_slice(), b.as_slice());
    for (j, oc) in out.as_mut_slice().chunks_exact_mut(r.max(1)).enumerate() {
        for p in 0..k {
            let bpj = bv[j * k + p];
            for (o, &x) in oc.iter_mut().zip(&av[p * r..(p + 1) * r]) {
                *o += x * bpj;
            }
        }
    }
    out
}

/// The `q`-point Gauss–Legendre nodes and weights on `[0, 1]` (Newton on the Legendre
/// polynomial's three-term recurrence).
fn gauss_legendre(q: usize) -> Vec<(f64, f64)> {
    (0..q)
        .map(|i| {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (q as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=q {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
                dp = q as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() <= 1e-16 {
                    break;
                }
            }
            ((x + 1.0) / 2.0, 1.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// `r_q(x) = Σ_j w_j x / (1 + x_j x)`, the `[q/q]` Padé approximant of `log(1 + x)` in
/// partial fractions (Higham, 2001).
fn pade_log(nodes: &[(f64, f64)], x: f64) -> f64 {
    nodes.iter().map(|&(xj, wj)| wj * x / (1.0 + xj * x)).sum()
}

/// The principal matrix logarithm of `m` (no eigenvalue on the closed negative real axis), by
/// inverse scaling and squaring (Higham, *Functions of Matrices*, 2008, §11.5).
///
/// Square roots (Denman–Beavers in product form, one inverse per iteration) are taken until
/// `ν = ‖M^{1/2^s} − I‖₁ ≤ 1/2`; then `log(I + X) ≈ r_q(X) = Σ_j w_j X (I + x_j X)⁻¹` with the
/// fewest Gauss–Legendre points `q` whose scalar error at `−ν` is within `4 ε` (relative; the
/// rounding of its own evaluation is of that order)
/// (Kenney and Laub: `‖r_q(X) − log(I + X)‖ ≤ |r_q(−ν) − log(1 − ν)|`), and
/// `log M = 2^s r_q(X)`. A discrete model at 100 Hz (`ν ≈ 0.25`) needs no square root and
/// `q = 7`: seven `13 × 13` solves, where 40 terms of the power series of `log(I + X)` after a
/// square root took nine times the arithmetic.
pub fn logm(m: &DMatrix<f64>) -> Result<DMatrix<f64>, ControlError> {
    let n = m.nrows();
    let eye = DMatrix::<f64>::identity(n, n);
    let mut y = m.clone();
    let mut s = 0i32;
    let mut nu = norm1(&(&y - &eye));
    while nu > 0.5 {
        if s > 40 {
            return Err(ControlError::Log(
                "no convergence of the square roots".into(),
            ));
        }
        // Denman–Beavers, product form: M → I, Y → √m.
        let mut mk = y.clone();
        let mut converged = false;
        for _ in 0..60 {
            let mi = mk
                .clone()
                .try_inverse()
                .ok_or_else(|| ControlError::Log("a singular iterate".into()))?;
            y = &y * (&eye + &mi) * 0.5;
            mk = (&eye * 2.0 + &mk + &mi) * 0.25;
            if norm1(&(&mk - &eye)) <= 1e-15 * n as f64 {
                converged = true;
                break;
            }
        }
        if !converged || !y.iter().all(|v| v.is_finite()) {
            return Err(ControlError::Log("no convergence of a square root".into()));
        }
        s += 1;
        nu = norm1(&(&y - &eye));
    }
    let nodes = pade_rule(nu);
    // The solves in faer (blocked triangular solves; nalgebra's column-by-column ones took
    // three quarters of the time at 13 × 13).
    let x = faer::Mat::<f64>::from_fn(n, n, |r, c| y[(r, c)] - eye[(r, c)]);
    let mut sum = faer::Mat::<f64>::zeros(n, n);
    for &(xj, wj) in nodes {
        let den = faer::Mat::<f64>::from_fn(n, n, |r, c| {
            if r == c {
                1.0 + xj * x[(r, c)]
            } else {
                xj * x[(r, c)]
            }
        });
        let z = faer::linalg::solvers::Solve::solve(&den.partial_piv_lu(), &x);
        if !z.as_ref().is_all_finite() {
            return Err(ControlError::Log("a singular Padé denominator".into()));
        }
        sum += &z * faer::Scale(wj);
    }
    let k = 2f64.powi(s);
    Ok(DMatrix::from_fn(n, n, |r, c| sum[(r, c)] * k))
}

/// The fewest Gauss–Legendre points whose `[q/q]` Padé approximant of `log(1 + x)` is within
/// `4 ε` (relative) at `x = −ν`, which bounds its error on any `X` with `‖X‖₁ ≤ ν` (Kenney and
/// Laub); see [`logm`].
fn pade_rule(nu: f64) -> &'static [(f64, f64)] {
    let exact = (-nu).ln_1p();
    pade_nodes()
        .iter()
        .find(|g| (pade_log(g, -nu) - exact).abs() <= 4.0 * f64::EPSILON * exact.abs())
        .unwrap_or(&pade_nodes()[MAX_PADE - 1])
}

/// The most Gauss–Legendre points [`logm`] uses.
const MAX_PADE: usize = 16;

/// The Gauss–Legendre rules of 1 to [`MAX_PADE`] points, computed once.
fn pade_nodes() -> &'static [Vec<(f64, f64)>] {
    static NODES: std::sync::OnceLock<Vec<Vec<(f64, f64)>>> = std::sync::OnceLock::new();
    NODES.get_or_init(|| (1..=MAX_PADE).map(gauss_legendre).collect())
}

/// `(A_c, B_c)` of the discrete `(A, B)` at period `dt`: the exact inverse of the zero-order hold,
/// `[A_c B_c; 0 0] = log([A B; 0 I]) / T`.
///
/// When `ν = ‖M − I‖₁ ≤ 1/2` for `M = [A B; 0 I]` (a model sampled fast enough for its
/// dynamics: no square root is needed), the Padé sum of [`logm`] is formed on the `n` state rows
/// only. With `X = M − I = [A − I, B; 0, 0]` each term's `(I + x_j X)⁻¹ X` is
/// `[D_j⁻¹ (A − I), D_j⁻¹ B; 0, 0]` with `D_j = I + x_j (A − I)`: one `n × n` factorisation and
/// `n + m` right-hand sides per Gauss–Legendre point, where the `(n + m)`-square form solved
/// `n + m` right-hand sides against an `(n + m)`-square factor. Otherwise [`logm`] of the whole
/// `M`.
pub fn to_continuous(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    dt: f64,
) -> Result<(DMatrix<f64>, DMatrix<f64>), ControlError> {
    let (n, m) = (a.nrows(), b.ncols());
    // (ν below would not see a NaN: f64::max drops it.)
    if !a.iter().chain(b.iter()).all(|v| v.is_finite()) {
        return Err(ControlError::Log(
            "the model holds a NaN or an infinity".into(),
        ));
    }
    let col_sum = |j: usize| -> f64 {
        if j < n {
            (0..n)
                .map(|i| (a[(i, j)] - f64::from(u8::from(i == j))).abs())
                .sum()
        } else {
            b.column(j - n).iter().map(|v| v.abs()).sum()
        }
    };
    let nu = (0..n + m).map(col_sum).fold(0.0, f64::max);
    if nu > 0.5 {
        let mut aug = DMatrix::<f64>::identity(n + m, n + m);
        aug.view_mut((0, 0), (n, n)).copy_from(a);
        aug.view_mut((0, n), (n, m)).copy_from(b);
        let l = logm(&aug)? / dt;
        return Ok((
            l.view((0, 0), (n, n)).into_owned(),
            l.view((0, n), (n, m)).into_owned(),
        ));
    }
    let w = n + m;
    // The state rows of X = M − I, column-major n × (n + m): [A − I, B].
    let mut x = vec![0.0; n * w];
    x[..n * n].copy_from_slice(a.as_slice());
    for i in 0..n {
        x[i * n + i] -= 1.0;
    }
    x[n * n..].copy_from_slice(b.as_slice());
    let (mut d, mut z, mut piv) = (vec![0.0; n * n], vec![0.0; n * w], vec![0usize; n]);
    let mut sum = vec![0.0; n * w];
    for &(xj, wj) in pade_rule(nu) {
        for (dv, xv) in d.iter_mut().zip(&x[..n * n]) {
            *dv = xj * xv;
        }
        for i in 0..n {
            d[i * n + i] += 1.0;
        }
        if !small_lu::factor(&mut d, n, &mut piv) {
            return Err(ControlError::Log("a singular Padé denominator".into()));
        }
        z.copy_from_slice(&x);
        small_lu::solve(&d, n, &piv, &mut z, w);
        for (sv, zv) in sum.iter_mut().zip(&z) {
            *sv += wj * zv;
        }
    }
    if !sum.iter().all(|v| v.is_finite()) {
        return Err(ControlError::Log("a singular Padé denominator".into()));
    }
    Ok((
        DMatrix::from_fn(n, n, |r, c| sum[c * n + r] / dt),
        DMatrix::from_fn(n, m, |r, c| sum[(n + c) * n + r] / dt),
    ))
}

/// The zero-order-hold discretisation of `(A_c, B_c)` at `dt` (the inverse of [`to_continuous`]).
pub fn to_discrete(ac: &DMatrix<f64>, bc: &DMatrix<f64>, dt: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let (n, m) = (ac.nrows(), bc.ncols());
    let mut aug = DMatrix::<f64>::zeros(n + m, n + m);
    aug.view_mut((0, 0), (n, n)).copy_from(&(ac * dt));
    aug.view_mut((0, n), (n, m)).copy_from(&(bc * dt));
    let e = aug.exp();
    (
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, m)).into_owned(),
    )
}

/// A real matrix with eigenvalues `poles` (complex ones in conjugate pairs).
fn pole_matrix(poles: &[(f64, f64)]) -> Result<DMatrix<f64>, ControlError> {
    let n = poles.len();
    let mut l = DMatrix::zeros(n, n);
    let mut i = 0;
    while i < n {
        let (re, im) = poles[i];
        if !(re.is_finite() && im.is_finite()) {
            return Err(ControlError::Place(format!("pole {i} is not finite")));
        }
        if im == 0.0 {
            l[(i, i)] = re;
            i += 1;
        } else {
            let ok = poles
                .get(i + 1)
                .is_some_and(|&(r2, i2)| (r2 - re).abs() <= 1e-12 && (i2 + im).abs() <= 1e-12);
            if !ok {
                return Err(ControlError::Place(format!(
                    "complex pole {re}{im:+}j must be followed by its conjugate"
                )));
            }
            l[(i, i)] = re;
            l[(i + 1, i + 1)] = re;
            l[(i, i + 1)] = im;
            l[(i + 1, i)] = -im;
            i += 2;
        }
    }
    Ok(l)
}

/// A small deterministic generator for the parameter matrices.
fn lcg(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// State feedback `K` (m × n) with `eig(A − B K)` = `poles` (see the module docs).
pub fn place(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    poles: &[(f64, f64)],
) -> Result<DMatrix<f64>, ControlError> {
    let (n, m) = (a.nrows(), b.ncols());
    if poles.len() != n {
        return Err(ControlError::Place(format!(
            "{} poles given for a model of order {n}",
            poles.len()
        )));
    }
    let lam = pole_matrix(poles)?;
    // A X − X Λ = B H, solved block by block of Λ (1 × 1 for a real pole, 2 × 2 for a complex
    // pair): `(A − λ I) x_i = r_i`, or for `re ± im j` on columns i, i + 1
    // `[[A − re I, im I], [−im I, A − re I]] [x_i; x_i+1] = [r_i; r_i+1]`. Each block is
    // factored once for all the trial parameter matrices: n solves of order n (or 2n) instead
    // of one of order n² (the Kronecker form `(I ⊗ A − Λᵀ ⊗ I) vec X = vec(B H)`).
    let singular = || {
        ControlError::Place(
            "A and the desired poles share an eigenvalue (the Sylvester equation is singular)"
                .into(),
        )
    };
    // Per block, W = (block system)⁻¹ (I ⊗ B), factored once: the block's columns of X for a
    // parameter matrix H are then W times H's columns (n × m products per trial instead of
    // solves). Each W is `size·n × size·m`, column-major, in one buffer.
    let mut blocks: Vec<(usize, usize, Vec<f64>)> = Vec::new();
    let mut sys = vec![0.0; 4 * n * n];
    let mut piv = vec![0usize; 2 * n];
    let mut i = 0;
    while i < n {
        let re = lam[(i, i)];
        let size = if i + 1 < n && lam[(i, i + 1)] != 0.0 {
            2
        } else {
            1
        };
        let (rows, cols) = (size * n, size * m);
        let sys = &mut sys[..rows * rows];
        sys.fill(0.0);
        let mut w = vec![0.0; rows * cols];
        for bk in 0..size {
            for c in 0..n {
                let col = &mut sys[(bk * n + c) * rows + bk * n..][..n];
                col.copy_from_slice(a.column(c).as_slice());
                col[c] -= re;
            }
            for c in 0..m {
                w[(bk * m + c) * rows + bk * n..][..n].copy_from_slice(b.column(c).as_slice());
            }
        }
        if size == 2 {
            let im = lam[(i, i + 1)];
            for r in 0..n {
                sys[(n + r) * rows + r] = im;
                sys[r * rows + n + r] = -im;
            }
        }
        if !small_lu::factor(sys, rows, &mut piv) {
            return Err(singular());
        }
        small_lu::solve(sys, rows, &piv, &mut w, cols);
        if !w.iter().all(|v| v.is_finite()) {
            return Err(singular());
        }
        blocks.push((i, size, w));
        i += size;
    }
    // The best-conditioned trial so far: (cond(X), H, X, X⁻¹), X and X⁻¹ column-major n × n.
    type Trial = (f64, DMatrix<f64>, Vec<f64>, Vec<f64>);
    let mut best: Option<Trial> = None;
    let (mut x, mut lu, mut xi) = (vec![0.0; n * n], vec![0.0; n * n], vec![0.0; n * n]);
    let mut hv = vec![0.0; 2 * m];
    for seed in 1..=12u64 {
        let mut r = lcg(seed);
        let h = DMatrix::from_fn(m, n, |_, _| r());
        for (start, size, w) in &blocks {
            let rows = size * n;
            for bk in 0..*size {
                hv[bk * m..(bk + 1) * m].copy_from_slice(h.column(start + bk).as_slice());
            }
            // X's columns start..start + size = W h (gemv, W column-major rows × size·m).
            for bk in 0..*size {
                let col = &mut x[(start + bk) * n..][..n];
                col.fill(0.0);
                for (j, &hj) in hv[..size * m].iter().enumerate() {
                    let wc = &w[j * rows + bk * n..][..n];
                    for (xv, &wv) in col.iter_mut().zip(wc) {
                        *xv += wv * hj;
                    }
                }
            }
        }
        lu.copy_from_slice(&x);
        if !small_lu::factor(&mut lu, n, &mut piv) {
            continue;
        }
        small_lu::inverse(&lu, n, &piv, &mut xi);
        // The 1-norm condition number, from the inverse that K needs anyway.
        let cond = norm1_cols(&x, n) * norm1_cols(&xi, n);
        if !cond.is_finite() {
            continue;
        }
        if best.as_ref().is_none_or(|(c, ..)| cond < *c) {
            best = Some((cond, h, x.clone(), xi.clone()));
        }
    }
    let (_, h, x, xi) = best.ok_or_else(|| {
        ControlError::Place(
            "no parameter matrix gave an invertible X: is (A, B) controllable?".into(),
        )
    })?;
    let (x, xi) = (
        DMatrix::from_column_slice(n, n, &x),
        DMatrix::from_column_slice(n, n, &xi),
    );
    let k = mul(&h, &xi);
    // Check the placement: X⁻¹ (A − B K) X = Λ + F with F = X⁻¹ (A X − X Λ − B H), the
    // Sylvester equation's residual. Λ is normal (real poles and 2 × 2 blocks `[a b; −b a]`),
    // so by Bauer–Fike every eigenvalue of A − B K lies within ‖F‖₂ ≤ ‖F‖_F of a desired pole.
    let f = mul(&xi, &(mul(a, &x) - mul(&x, &lam) - mul(b, &h)));
    let scale = poles.iter().map(|(r, i)| r.hypot(*i)).fold(1.0, f64::max);
    let d = f.norm();
    if d.is_nan() || d > 1e-6 * scale {
        return Err(ControlError::Place(format!(
            "the placed poles may miss the desired ones by {d:.2e} (ill-conditioned: is (A, B) controllable?)"
        )));
    }
    Ok(k)
}

/// Eq. 8: `G = −[C (A − B K)⁻¹ B]⁻¹`.
pub fn output_gain(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    k: &DMatrix<f64>,
) -> Result<DMatrix<f64>, ControlError> {
    // (the small in-place LU: nalgebra's dynamic one costs more in set-up than in arithmetic
    // at these sizes)
    let (n, p) = (a.nrows(), c.nrows());
    let mut acl = a - mul(b, k);
    let mut piv = vec![0usize; n.max(p)];
    if !small_lu::factor(acl.as_mut_slice(), n, &mut piv) {
        return Err(ControlError::Gain("A - B K is singular".into()));
    }
    let mut acl_b = b.clone();
    small_lu::solve(acl.as_slice(), n, &piv, acl_b.as_mut_slice(), b.ncols());
    let mut m = mul(c, &acl_b);
    if m.nrows() != m.ncols() || !small_lu::factor(m.as_mut_slice(), p, &mut piv) {
        return Err(ControlError::Gain("C (A - B K)^-1 B is singular".into()));
    }
    let mut g = DMatrix::zeros(p, p);
    small_lu::inverse(m.as_slice(), p, &piv, g.as_mut_slice());
    if !g.iter().all(|v| v.is_finite()) {
        return Err(ControlError::Gain("C (A - B K)^-1 B is singular".into()));
    }
    Ok(-g)
}

/// The controller of Eq. 6–8 on a continuous model.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Controller {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub c: DMatrix<f64>,
    pub k: DMatrix<f64>,
    pub g: DMatrix<f64>,
    pub poles: Vec<(f64, f64)>,
}

impl Controller {
    /// Places `poles` on the continuous equivalent of the discrete model.
    pub fn design(model: &crate::lti::Lti, poles: &[(f64, f64)]) -> Result<Self, ControlError> {
        let (a, b) = to_continuous(&model.a, &model.b, model.dt)?;
        let k = place(&a, &b, poles)?;
        let g = output_gain(&a, &b, &model.c, &k)?;
        Ok(Self {
            a,
            b,
            c: model.c.clone(),
            k,
            g,
            poles: poles.to_vec(),
        })
    }

    /// The state at which the closed loop rests with output `sigma`:
    /// `x = −(A − B K)⁻¹ B G σ` (so `C x = σ`).
    pub fn rest_state(&self, sigma: &DVector<f64>) -> DVector<f64> {
        let acl = &self.a - &self.b * &self.k;
        match acl.lu().solve(&(&self.b * &self.g * sigma)) {
            Some(v) => -v,
            None => DVector::zeros(self.a.nrows()),
        }
    }

    /// The input the closed loop settles on when it holds `σ_d`: `u = −K x + G σ_d` at the rest
    /// state, `(I + K (A − B K)⁻¹ B) G σ_d`. Fed open loop to the real plant, it shows how far
    /// the model's DC gain is from the plant's (METHOD-NOTES: check the DC gain against the
    /// plant, not the model; on the model `G` makes the error zero by construction).
    pub fn steady_input(&self, sigma_d: &DVector<f64>) -> DVector<f64> {
        let x = self.rest_state(sigma_d);
        &self.g * sigma_d - &self.k * x
    }

    /// Simulates `u = −K x + G σ_d` (Eq. 7) from `x0`, exactly discretised at `dt`, for `steps`
    /// samples; one output row per sample (the first is `C x0`).
    pub fn simulate(
        &self,
        x0: &DVector<f64>,
        sigma_d: &DVector<f64>,
        dt: f64,
        steps: usize,
    ) -> DMatrix<f64> {
        let acl = &self.a - &self.b * &self.k;
        let (phi, gam) = to_discrete(&acl, &self.b, dt);
        let drive = gam * (&self.g * sigma_d);
        let mut x = x0.clone();
        let mut y = DMatrix::zeros(steps, self.c.nrows());
        for k in 0..steps {
            y.row_mut(k).copy_from(&(&self.c * &x).transpose());
            x = &phi * &x + &drive;
        }
        y
    }
}

/// Default closed-loop poles for order `n`: real, from −4 to −(4 + n − 1) rad/s (settling in
/// about a second, as a reach-to-grasp does).
pub fn default_poles(n: usize) -> Vec<(f64, f64)> {
    (0..n).map(|k| (-(4.0 + k as f64), 0.0)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random(n: usize, m: usize, seed: u64) -> DMatrix<f64> {
        let mut r = lcg(seed);
        DMatrix::from_fn(n, m, |_, _| r())
    }

    #[test]
    fn logm_inverts_the_matrix_exponential() {
        let a = random(6, 6, 3) * 0.8;
        let l = logm(&a.exp()).unwrap();
        assert!((l.exp() - a.exp()).abs().max() < 1e-11);
        let (ac, bc) = (
            random(5, 5, 4) - DMatrix::identity(5, 5) * 2.0,
            random(5, 2, 5),
        );
        let (ad, bd) = to_discrete(&ac, &bc, 0.01);
        let (ac2, bc2) = to_continuous(&ad, &bd, 0.01).unwrap();
        assert!((ac2 - ac).abs().max() < 1e-9);
        assert!((bc2 - bc).abs().max() < 1e-9);
    }

    #[test]
    fn the_state_rows_pade_sum_is_the_logarithm_of_the_whole_augmented_matrix() {
        // ν ≤ 1/2: to_continuous forms the Padé sum on the n state rows only; it must agree with
        // logm of the (n + m)-square [A B; 0 I], and its bottom rows are zero by construction.
        let (n, m) = (8, 5);
        let (ac, bc) = (
            random(n, n, 11) - DMatrix::identity(n, n) * 3.0,
            random(n, m, 12),
        );
        let (ad, bd) = to_discrete(&ac, &bc, 0.02);
        let mut aug = DMatrix::<f64>::identity(n + m, n + m);
        aug.view_mut((0, 0), (n, n)).copy_from(&ad);
        aug.view_mut((0, n), (n, m)).copy_from(&bd);
        let l = logm(&aug).unwrap() / 0.02;
        let (a2, b2) = to_continuous(&ad, &bd, 0.02).unwrap();
        assert!((&a2 - l.view((0, 0), (n, n))).abs().max() < 1e-12);
        assert!((&b2 - l.view((0, n), (n, m))).abs().max() < 1e-12);
        assert!(l.view((n, 0), (m, n + m)).abs().max() < 1e-12);
        // A slow sampling (ν > 1/2) takes logm's square roots and still inverts the hold.
        let (ad, bd) = to_discrete(&ac, &bc, 0.5);
        let (a3, b3) = to_continuous(&ad, &bd, 0.5).unwrap();
        assert!((a3 - &ac).abs().max() < 1e-8 && (b3 - &bc).abs().max() < 1e-8);
        // A NaN in the model is an error, not a NaN controller.
        let mut bad = ad.clone();
        bad[(2, 3)] = f64::NAN;
        assert!(to_continuous(&bad, &bd, 0.5).is_err());
        let (ad, mut bd) = to_discrete(&ac, &bc, 0.02);
        bd[(1, 1)] = f64::NAN;
        assert!(
            matches!(to_continuous(&ad, &bd, 0.02), Err(ControlError::Log(m)) if m.contains("NaN"))
        );
    }

    #[test]
    fn pole_placement_puts_the_poles_where_asked_and_g_zeroes_the_error() {
        let (a, b, c) = (random(8, 8, 7), random(8, 5, 8), random(5, 8, 9));
        let poles = [
            (-3.0, 2.0),
            (-3.0, -2.0),
            (-4.0, 0.0),
            (-5.0, 0.0),
            (-6.0, 0.0),
            (-7.0, 0.0),
            (-8.0, 1.0),
            (-8.0, -1.0),
        ];
        let k = place(&a, &b, &poles).unwrap();
        let got: Vec<(f64, f64)> = (&a - &b * &k)
            .complex_eigenvalues()
            .iter()
            .map(|z| (z.re, z.im))
            .collect();
        assert!(crate::lti::pole_distance(&got, &poles) < 1e-8);
        let g = output_gain(&a, &b, &c, &k).unwrap();
        let ctl = Controller {
            a,
            b,
            c,
            k,
            g,
            poles: poles.to_vec(),
        };
        let sd = DVector::from_vec(vec![0.3, -0.2, 0.5, 0.1, -0.4]);
        let y = ctl.simulate(&DVector::zeros(8), &sd, 0.01, 1500);
        let last = y.row(1499).transpose();
        assert!((last - &sd).abs().max() < 1e-9);
        assert!(place(&ctl.a, &ctl.b, &poles[..3]).is_err());
        assert!(
            place(&ctl.a, &ctl.b, &[(-1.0, 1.0); 8]).is_err(),
            "unpaired complex poles"
        );
    }
}
