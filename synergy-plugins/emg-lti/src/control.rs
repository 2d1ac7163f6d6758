//! The output-regulation controller of §II-D (Eq. 6–8) on the continuous-time equivalent of the
//! identified model.
//!
//! - **Continuous time**: the exact inverse of the zero-order hold, `[A_c B_c; 0 0] =
//!   log([A B; 0 I]) / T` ([`to_continuous`]), the matrix logarithm by inverse scaling and
//!   squaring (Denman–Beavers square roots until `‖M − I‖ < 1/4`, then the series of
//!   `log(I + X)`).
//! - **Pole placement** (MIMO, [`place`]): the Sylvester-equation method (Bhattacharyya and de
//!   Souza, 1982). For a real matrix `Λ` with the desired poles (a 2×2 block `[a b; −b a]` per
//!   pair `a ± jb`) and a parameter matrix `H` (m × n), solve `A X − X Λ = B H`; then
//!   `K = H X⁻¹` gives `A − B K = X Λ X⁻¹`, whose eigenvalues are the desired ones. `X` must be
//!   invertible, which holds generically when `(A, B)` is controllable and `A`, `Λ` share no
//!   eigenvalue; among a few seeded `H` the best-conditioned `X` is kept. The placed poles are
//!   checked before `K` is returned.
//! - **Input gain**: `G = −[C (A − B K)⁻¹ B]⁻¹` (Eq. 8), so `σ → σ_d` with zero steady-state
//!   error on the model.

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
    (0..m.ncols())
        .map(|j| m.column(j).iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// The principal matrix logarithm of `m` (no eigenvalue on the closed negative real axis).
pub fn logm(m: &DMatrix<f64>) -> Result<DMatrix<f64>, ControlError> {
    let n = m.nrows();
    let eye = DMatrix::<f64>::identity(n, n);
    let mut y = m.clone();
    let mut k = 0u32;
    while norm1(&(&y - &eye)) > 0.25 {
        if k > 40 {
            return Err(ControlError::Log(
                "no convergence of the square roots".into(),
            ));
        }
        // Denman–Beavers: Y → √M.
        let mut z = eye.clone();
        let mut yy = y.clone();
        for _ in 0..60 {
            let yi = yy
                .clone()
                .try_inverse()
                .ok_or_else(|| ControlError::Log("a singular iterate".into()))?;
            let zi = z
                .clone()
                .try_inverse()
                .ok_or_else(|| ControlError::Log("a singular iterate".into()))?;
            let next = (&yy + &zi) * 0.5;
            z = (&z + &yi) * 0.5;
            let done = norm1(&(&next - &yy)) <= 1e-15 * norm1(&next);
            yy = next;
            if done {
                break;
            }
        }
        y = yy;
        k += 1;
    }
    // log(I + X) = Σ (−1)^{j+1} X^j / j, ‖X‖ ≤ 1/4: 40 terms reach 1e-24.
    let x = &y - &eye;
    let mut term = x.clone();
    let mut sum = DMatrix::zeros(n, n);
    for j in 1..=40 {
        let sign = if j % 2 == 1 { 1.0 } else { -1.0 };
        sum += &term * (sign / j as f64);
        term = &term * &x;
    }
    Ok(sum * 2f64.powi(k as i32))
}

/// `(A_c, B_c)` of the discrete `(A, B)` at period `dt`: the exact inverse of the zero-order hold.
pub fn to_continuous(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    dt: f64,
) -> Result<(DMatrix<f64>, DMatrix<f64>), ControlError> {
    let (n, m) = (a.nrows(), b.ncols());
    let mut aug = DMatrix::<f64>::identity(n + m, n + m);
    aug.view_mut((0, 0), (n, n)).copy_from(a);
    aug.view_mut((0, n), (n, m)).copy_from(b);
    let l = logm(&aug)? / dt;
    Ok((
        l.view((0, 0), (n, n)).into_owned(),
        l.view((0, n), (n, m)).into_owned(),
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
    let mut blocks = Vec::new();
    let mut i = 0;
    while i < n {
        let re = lam[(i, i)];
        let size = if i + 1 < n && lam[(i, i + 1)] != 0.0 {
            2
        } else {
            1
        };
        let mut sys = DMatrix::<f64>::zeros(size * n, size * n);
        for bk in 0..size {
            let mut d = sys.view_mut((bk * n, bk * n), (n, n));
            d.copy_from(a);
            for r in 0..n {
                d[(r, r)] -= re;
            }
        }
        if size == 2 {
            let im = lam[(i, i + 1)];
            for r in 0..n {
                sys[(r, n + r)] = im;
                sys[(n + r, r)] = -im;
            }
        }
        blocks.push((i, size, sys.lu()));
        i += size;
    }
    let mut best: Option<(f64, DMatrix<f64>)> = None;
    for seed in 1..=12u64 {
        let mut r = lcg(seed);
        let h = DMatrix::from_fn(m, n, |_, _| r());
        let rhs = b * &h;
        let mut x = DMatrix::<f64>::zeros(n, n);
        for (start, size, lu) in &blocks {
            let cols = DVector::from_column_slice(
                rhs.view((0, *start), (n, *size)).into_owned().as_slice(),
            );
            let sol = lu.solve(&cols).ok_or_else(singular)?;
            x.view_mut((0, *start), (n, *size))
                .copy_from_slice(sol.as_slice());
        }
        let sv = x.clone().singular_values();
        let cond = sv.max() / sv.min();
        if !cond.is_finite() {
            continue;
        }
        let Some(xi) = x.try_inverse() else { continue };
        let k = &h * xi;
        if best.as_ref().is_none_or(|(c, _)| cond < *c) {
            best = Some((cond, k));
        }
    }
    let (_, k) = best.ok_or_else(|| {
        ControlError::Place(
            "no parameter matrix gave an invertible X: is (A, B) controllable?".into(),
        )
    })?;
    // Check the placement.
    let got: Vec<(f64, f64)> = (a - b * &k)
        .complex_eigenvalues()
        .iter()
        .map(|c| (c.re, c.im))
        .collect();
    let scale = poles.iter().map(|(r, i)| r.hypot(*i)).fold(1.0, f64::max);
    let d = crate::lti::pole_distance(&got, poles);
    if d > 1e-6 * scale {
        return Err(ControlError::Place(format!(
            "the placed poles miss the desired ones by {d:.2e} (ill-conditioned: is (A, B) controllable?)"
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
    let acl = a - b * k;
    let inv = acl
        .try_inverse()
        .ok_or_else(|| ControlError::Gain("A - B K is singular".into()))?;
    (c * inv * b)
        .try_inverse()
        .map(|m| -m)
        .ok_or_else(|| ControlError::Gain("C (A - B K)^-1 B is singular".into()))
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
