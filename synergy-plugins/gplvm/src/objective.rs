//! The fit's objective: the negative log marginal likelihood of the back-constrained GP (Xu et
//! al. Eq. 9, kernel Eq. 10, back constraints Eq. 11–12) and its analytic gradient.
//!
//! One evaluation costs about `N³` flops in faer's dense kernels (the Cholesky factor of `K`, `N³/3`;
//! `K⁻¹` from it, `2N³/3`) and `O(N² q)` in two passes over the lower triangle (building `K`, then
//! the gradient). Every `N × N` buffer is kept in a [`Workspace`] between evaluations, and only
//! lower triangles are formed (`K`, `K⁻¹` and `W = ∂NLL/∂K` are symmetric).

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt;
use faer::linalg::matmul::triangular::BlockStructure;
use faer::{Accum, Mat, MatRef, Par};
use std::cell::RefCell;

/// The last point the objective was computed at: (parameters, NLL, gradient).
type Evaluated = (Vec<f64>, f64, Vec<f64>);

/// The objective over `p = [A (row-major N × q), ln θ_r, ln γ_r, ln θ_bias, ln θ_white]`.
pub(crate) struct Objective {
    /// `N × D`, centred, degrees.
    pub(crate) y: Mat<f64>,
    /// `K_bc` (Eq. 12), `N × N`.
    pub(crate) kbc: Mat<f64>,
    /// The latent dimension.
    pub(crate) q: usize,
    par: Par,
    /// How many times the objective was computed (cache hits not counted).
    evaluations: std::cell::Cell<u64>,
    cache: RefCell<Option<Evaluated>>,
    ws: RefCell<Workspace>,
}

/// The buffers of one evaluation, kept between evaluations.
struct Workspace {
    /// `X = K_bc A` (Eq. 11), `N × q`.
    x: Mat<f64>,
    /// `r_ij = exp(−½ γ_r ‖x_i − x_j‖²)`, lower triangle, column-major `N × N`.
    r: Vec<f64>,
    /// `K` (Eq. 10), then its Cholesky factor `L`, in the lower triangle (the upper stays 0).
    k: Mat<f64>,
    /// `K⁻¹`, then `K⁻¹ − α αᵀ / D` (so `W = ½ D ·` this), lower triangle.
    w: Mat<f64>,
    /// `α = K⁻¹ Y`, `N × D`.
    alpha: Mat<f64>,
    /// `∂NLL/∂X` (up to a constant factor while it is summed), then `∂NLL/∂A`, `N × q`.
    gx: Mat<f64>,
    ga: Mat<f64>,
    /// One column's `w_ij r_ij`.
    t: Vec<f64>,
    stack: MemBuffer,
}

impl Objective {
    pub(crate) fn new(y: Mat<f64>, kbc: Mat<f64>, q: usize) -> Self {
        let (n, d) = (y.nrows(), y.ncols());
        let par = Par::Seq;
        let req = StackReq::any_of(&[
            llt::factor::cholesky_in_place_scratch::<f64>(n, par, Default::default()),
            llt::solve::solve_in_place_scratch::<f64>(n, d, par),
            llt::inverse::inverse_scratch::<f64>(n, par),
        ]);
        let ws = Workspace {
            x: Mat::zeros(n, q),
            r: vec![0.0; n * n],
            k: Mat::zeros(n, n),
            w: Mat::zeros(n, n),
            alpha: Mat::zeros(n, d),
            gx: Mat::zeros(n, q),
            ga: Mat::zeros(n, q),
            t: vec![0.0; n],
            stack: MemBuffer::new(req),
        };
        Self {
            y,
            kbc,
            q,
            par,
            evaluations: std::cell::Cell::new(0),
            cache: RefCell::new(None),
            ws: RefCell::new(ws),
        }
    }

    /// How many times the objective was computed so far.
    pub(crate) fn evaluations(&self) -> u64 {
        self.evaluations.get()
    }

    pub(crate) fn n(&self) -> usize {
        self.y.nrows()
    }

    /// The negative log marginal likelihood (Eq. 9) at `p` and its gradient; `(∞, 0)` where `K`
    /// is not positive definite. The last point's value is cached (a line search asks twice).
    pub(crate) fn eval(&self, p: &[f64]) -> (f64, Vec<f64>) {
        if let Some((pp, f, g)) = self.cache.borrow().as_ref() {
            if pp == p {
                return (*f, g.clone());
            }
        }
        let (nll, g) = self.compute(p);
        self.evaluations.set(self.evaluations.get() + 1);
        *self.cache.borrow_mut() = Some((p.to_vec(), nll, g.clone()));
        (nll, g)
    }

    fn compute(&self, p: &[f64]) -> (f64, Vec<f64>) {
        let (n, q, d) = (self.n(), self.q, self.y.ncols());
        let par = self.par;
        let off = n * q;
        let (tr, gr, tb, tw) = (
            p[off].exp(),
            p[off + 1].exp(),
            p[off + 2].exp(),
            p[off + 3].exp(),
        );
        let mut ws = self.ws.borrow_mut();
        let Workspace {
            x,
            r,
            k,
            w,
            alpha,
            gx,
            ga,
            t,
            stack,
        } = &mut *ws;
        let stack = MemStack::new(stack);

        // X = K_bc A (Eq. 11)
        let a = MatRef::from_row_major_slice(&p[..off], n, q);
        faer::linalg::matmul::matmul(x.as_mut(), Accum::Replace, self.kbc.as_ref(), a, 1.0, par);

        // r and K (Eq. 10), lower triangles, column by column
        for j in 0..n {
            let rc = &mut r[j * n..(j + 1) * n];
            rc[j..].fill(0.0);
            for c in 0..q {
                let xc = x.col_as_slice(c);
                let xj = xc[j];
                for (s, xi) in rc[j..].iter_mut().zip(&xc[j..]) {
                    *s += (xi - xj) * (xi - xj);
                }
            }
            let kc = k.col_as_slice_mut(j);
            for (ri, ki) in rc[j..].iter_mut().zip(&mut kc[j..]) {
                *ri = (-0.5 * gr * *ri).exp();
                *ki = tr * *ri + tb;
            }
            kc[j] += tw;
        }

        // K = L Lᵀ; log |K| = 2 Σ ln L_ii
        if llt::factor::cholesky_in_place(
            k.as_mut(),
            Default::default(),
            par,
            stack,
            Default::default(),
        )
        .is_err()
        {
            return (f64::INFINITY, vec![0.0; p.len()]);
        }
        let logdet: f64 = 2.0 * (0..n).map(|i| k[(i, i)].ln()).sum::<f64>();
        // α = K⁻¹ Y, and Yᵀ K⁻¹ Y's trace
        alpha.copy_from(&self.y);
        llt::solve::solve_in_place(k.as_ref(), alpha.as_mut(), par, stack);
        let fit: f64 = (0..d)
            .map(|c| {
                let (yc, ac) = (self.y.col_as_slice(c), alpha.col_as_slice(c));
                yc.iter().zip(ac).map(|(y, a)| y * a).sum::<f64>()
            })
            .sum();
        let nll = 0.5 * d as f64 * logdet
            + 0.5 * fit
            + 0.5 * (n * d) as f64 * (2.0 * std::f64::consts::PI).ln();

        // W = ∂NLL/∂K = ½ (D K⁻¹ − α αᵀ) = h (K⁻¹ − α αᵀ / D), h = D / 2; lower triangle
        llt::inverse::inverse(w.as_mut(), k.as_ref(), par, stack);
        faer::linalg::matmul::triangular::matmul(
            w.as_mut(),
            BlockStructure::TriangularLower,
            Accum::Add,
            alpha.as_ref(),
            BlockStructure::Rectangular,
            alpha.transpose(),
            BlockStructure::Rectangular,
            -1.0 / d as f64,
            par,
        );
        let h = 0.5 * d as f64;

        // The gradient, over the lower triangle: with t_ij = w_ij r_ij (r_jj = 1),
        //   ∂/∂θ_r = h Σ_ij t_ij, ∂/∂θ_bias = h Σ_ij w_ij, ∂/∂θ_white = h Σ_i w_ii,
        //   ∂/∂γ_r = −½ h θ_r Σ_ij t_ij ‖x_i − x_j‖²,
        //   ∂/∂x_i = κ Σ_j t_ij (x_i − x_j), κ = −2 h θ_r γ_r;
        // each off-diagonal pair counted twice (both halves of the symmetric sums).
        let (mut s_t, mut s_w, mut s_td, mut s_diag) = (0.0, 0.0, 0.0, 0.0);
        gx.fill(0.0);
        for j in 0..n {
            let wc = &w.col_as_slice(j)[j..];
            let rc = &r[j * n + j..(j + 1) * n];
            s_diag += wc[0];
            s_t += wc[0] * rc[0];
            let (wc, rc) = (&wc[1..], &rc[1..]);
            let tc = &mut t[..wc.len()];
            for ((ti, wi), ri) in tc.iter_mut().zip(wc).zip(rc) {
                *ti = wi * ri;
            }
            s_t += 2.0 * sum(tc);
            s_w += 2.0 * sum(wc);
            for c in 0..q {
                let xc = x.col_as_slice(c);
                let xj = xc[j];
                let gc = gx.col_as_slice_mut(c);
                let (mut along, mut d2) = (0.0, 0.0);
                for ((g, xi), ti) in gc[j + 1..].iter_mut().zip(&xc[j + 1..]).zip(&*tc) {
                    let dx = xi - xj;
                    let v = ti * dx;
                    *g += v;
                    along += v;
                    d2 += v * dx;
                }
                gc[j] -= along;
                s_td += 2.0 * d2;
            }
        }
        s_w += s_diag;
        let kappa = -2.0 * h * tr * gr;
        for c in 0..q {
            gx.col_as_slice_mut(c).iter_mut().for_each(|v| *v *= kappa);
        }
        // ∂/∂A = K_bcᵀ ∂/∂X (K_bc symmetric)
        faer::linalg::matmul::matmul(
            ga.as_mut(),
            Accum::Replace,
            self.kbc.as_ref(),
            gx.as_ref(),
            1.0,
            par,
        );
        let mut g = vec![0.0; p.len()];
        for tt in 0..n {
            for c in 0..q {
                g[tt * q + c] = ga[(tt, c)];
            }
        }
        g[off] = h * s_t * tr;
        g[off + 1] = -0.5 * h * tr * s_td * gr;
        g[off + 2] = h * s_w * tb;
        g[off + 3] = h * s_diag * tw;
        (nll, g)
    }

    /// The optimiser sees the negative log-likelihood per datum, `NLL / (N·D)`: the same
    /// optimum, with gradients of order one, so the first quasi-Newton step stays moderate.
    pub(crate) fn scaled(&self, p: &[f64]) -> (f64, Vec<f64>) {
        let s = 1.0 / (self.y.nrows() * self.y.ncols()) as f64;
        let (f, g) = self.eval(p);
        (f * s, g.into_iter().map(|v| v * s).collect())
    }
}

/// A sum in four interleaved partial sums (independent chains the CPU can overlap).
fn sum(v: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let mut chunks = v.chunks_exact(4);
    for c in &mut chunks {
        for (a, x) in acc.iter_mut().zip(c) {
            *a += x;
        }
    }
    let tail: f64 = chunks.remainder().iter().sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::linalg::solvers::DenseSolveCore;

    fn toy(n: usize) -> (Objective, Vec<f64>) {
        let rows: Vec<[f64; 3]> = (0..n)
            .map(|i| {
                let t = i as f64 * 0.6;
                [30.0 * t.sin(), 20.0 * t.cos(), 10.0 * (2.0 * t).sin()]
            })
            .collect();
        let y = Mat::from_fn(n, 3, |i, c| rows[i][c]);
        let kbc = Mat::from_fn(n, n, |i, j| {
            let d2: f64 = (0..3).map(|c| (rows[i][c] - rows[j][c]).powi(2)).sum();
            (-0.5 * 0.001 * d2).exp()
        });
        let mut p: Vec<f64> = (0..n * 2)
            .map(|k| 0.05 * ((k * 7 % 11) as f64 - 5.0))
            .collect();
        p.extend([1.2, -0.4, 0.3, -0.8]);
        (Objective::new(y, kbc, 2), p)
    }

    /// Eq. 9 written out with faer's high-level solvers on the full matrices.
    fn reference_nll(obj: &Objective, p: &[f64]) -> f64 {
        let (n, q, d) = (obj.n(), obj.q, obj.y.ncols());
        let off = n * q;
        let (tr, gr, tb, tw) = (
            p[off].exp(),
            p[off + 1].exp(),
            p[off + 2].exp(),
            p[off + 3].exp(),
        );
        let x: Mat<f64> = Mat::from_fn(n, q, |i, c| {
            (0..n).map(|t| obj.kbc[(i, t)] * p[t * q + c]).sum()
        });
        let k = Mat::from_fn(n, n, |i, j| {
            let s: f64 = (0..q).map(|c| (x[(i, c)] - x[(j, c)]).powi(2)).sum();
            tr * (-0.5 * gr * s).exp() + tb + if i == j { tw } else { 0.0 }
        });
        let llt = k.llt(faer::Side::Lower).unwrap();
        let logdet: f64 = 2.0 * (0..n).map(|i| llt.L()[(i, i)].ln()).sum::<f64>();
        let kinv = llt.inverse();
        let a = &kinv * &obj.y;
        let fit: f64 = (0..n)
            .flat_map(|i| (0..d).map(move |c| (i, c)))
            .map(|(i, c)| obj.y[(i, c)] * a[(i, c)])
            .sum();
        0.5 * d as f64 * logdet
            + 0.5 * fit
            + 0.5 * (n * d) as f64 * (2.0 * std::f64::consts::PI).ln()
    }

    #[test]
    fn nll_matches_eq_9_written_out() {
        let (obj, p) = toy(23);
        let (f, _) = obj.eval(&p);
        let want = reference_nll(&obj, &p);
        assert!((f - want).abs() <= 1e-10 * want.abs(), "{f} vs {want}");
    }

    /// The workspace is reused between evaluations: nothing of one point leaks into the next.
    #[test]
    fn an_evaluation_does_not_depend_on_the_one_before() {
        let (obj, p) = toy(19);
        let (fresh, _) = toy(19);
        let mut p2 = p.clone();
        p2.iter_mut().for_each(|v| *v *= 1.7);
        let first = obj.eval(&p);
        let _ = obj.eval(&p2);
        *obj.cache.borrow_mut() = None;
        assert_eq!(obj.eval(&p), first);
        assert_eq!(fresh.eval(&p), first);
        assert_eq!(obj.evaluations(), 3);
    }
}
