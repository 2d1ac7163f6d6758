//! LU factorisation with partial pivoting for the controller design's small square systems
//! (order ≤ a few dozen), in place on column-major slices.
//!
//! Golub and Van Loan, *Matrix Computations* (4th ed.), Algorithm 3.4.1 (`P A = L U`, `L` unit
//! lower triangular) and §3.1 (the triangular solves), written as column sweeps so that every
//! inner loop runs down a contiguous column. At the controller's sizes (8 × 8 with 5 to 13
//! right-hand sides) a call to nalgebra's or faer's dynamic LU costs more in its set-up
//! (allocation, dispatch, blocking) than in its arithmetic; these loops have none of that and
//! allocate nothing.

/// Factors the `n × n` column-major `a` in place into `P A = L U` (`L`'s unit diagonal implied),
/// recording in `piv[k]` the row swapped with row `k` at step `k`. Returns `false` when a pivot
/// is zero or not finite (the matrix is singular to working precision, or it holds a NaN, which
/// the elimination carries to a pivot).
pub(crate) fn factor(a: &mut [f64], n: usize, piv: &mut [usize]) -> bool {
    debug_assert!(a.len() >= n * n && piv.len() >= n);
    for k in 0..n {
        let col = k * n;
        let mut p = k;
        let mut best = a[col + k].abs();
        for i in k + 1..n {
            let v = a[col + i].abs();
            if v > best {
                best = v;
                p = i;
            }
        }
        piv[k] = p;
        if !(best > 0.0 && best.is_finite()) {
            return false;
        }
        if p != k {
            for j in 0..n {
                a.swap(j * n + k, j * n + p);
            }
        }
        let inv = 1.0 / a[col + k];
        for v in &mut a[col + k + 1..col + n] {
            *v *= inv;
        }
        let (left, right) = a.split_at_mut((k + 1) * n);
        let l = &left[col + k + 1..col + n];
        for j in 0..n - k - 1 {
            let cj = &mut right[j * n..(j + 1) * n];
            let akj = cj[k];
            for (x, &lik) in cj[k + 1..].iter_mut().zip(l) {
                *x -= lik * akj;
            }
        }
    }
    true
}

/// Overwrites the `n × nrhs` column-major `b` with `A⁻¹ b`, from [`factor`]'s `lu` and `piv`.
///
/// Each elimination step is applied to every right-hand side before the next step (the columns
/// are independent work for the processor), and `U`'s diagonal is divided once per step.
pub(crate) fn solve(lu: &[f64], n: usize, piv: &[usize], b: &mut [f64], nrhs: usize) {
    debug_assert!(b.len() >= n * nrhs);
    let b = &mut b[..n * nrhs];
    for (k, &p) in piv[..n].iter().enumerate() {
        if p != k {
            for col in b.chunks_exact_mut(n) {
                col.swap(k, p);
            }
        }
    }
    sweeps(lu, n, b, None);
}

/// The two triangular sweeps on the permuted right-hand sides `b` (`n × nrhs`): `L y = P b`
/// (unit diagonal), then `U x = y`. Column `c` of `P b` is zero above row `first[c]` where
/// `first` is given, and its forward sweep starts there.
fn sweeps(lu: &[f64], n: usize, b: &mut [f64], first: Option<&[usize]>) {
    for k in 0..n {
        let l = &lu[k * n + k + 1..(k + 1) * n];
        for (c, col) in b.chunks_exact_mut(n).enumerate() {
            if first.is_some_and(|f| k < f[c]) {
                continue;
            }
            let (head, tail) = col.split_at_mut(k + 1);
            let xk = head[k];
            for (xi, &lik) in tail.iter_mut().zip(l) {
                *xi -= lik * xk;
            }
        }
    }
    for k in (0..n).rev() {
        let inv = 1.0 / lu[k * n + k];
        let u = &lu[k * n..k * n + k];
        for col in b.chunks_exact_mut(n) {
            let (head, tail) = col.split_at_mut(k);
            let xk = tail[0] * inv;
            tail[0] = xk;
            for (xi, &uik) in head.iter_mut().zip(u) {
                *xi -= uik * xk;
            }
        }
    }
}

/// `A⁻¹` into `inv` (`n × n`, column-major) from [`factor`]'s `lu` and `piv`: [`solve`] on the
/// permuted identity, whose column `c` is zero above its one, so that the forward sweep starts
/// there (`n³/6` multiply-adds instead of `n³/2`; `4n³/3` flops in all with the back sweep).
pub(crate) fn inverse(lu: &[f64], n: usize, piv: &[usize], inv: &mut [f64]) {
    let inv = &mut inv[..n * n];
    inv.fill(0.0);
    // Row i of P I is e_{perm[i]}ᵀ.
    let mut perm = [0usize; 64];
    let mut first = [0usize; 64];
    if n > perm.len() {
        for k in 0..n {
            inv[k * n + k] = 1.0;
        }
        solve(lu, n, piv, inv, n);
        return;
    }
    for (i, p) in perm[..n].iter_mut().enumerate() {
        *p = i;
    }
    for (k, &p) in piv[..n].iter().enumerate() {
        perm.swap(k, p);
    }
    for (i, &c) in perm[..n].iter().enumerate() {
        inv[c * n + i] = 1.0;
        first[c] = i;
    }
    sweeps(lu, n, inv, Some(&first[..n]));
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    #[test]
    fn solves_and_inverts_as_nalgebra_does() {
        let mut rng = synhand_core::rng::Rng::new(7);
        let mut r = move || rng.range(-1.0, 1.0);
        for n in [1usize, 2, 5, 8, 13, 70] {
            let a = DMatrix::from_fn(n, n, |_, _| r());
            let b = DMatrix::from_fn(n, 3, |_, _| r());
            let mut lu = a.as_slice().to_vec();
            let mut piv = vec![0; n];
            assert!(factor(&mut lu, n, &mut piv));
            let mut x = b.as_slice().to_vec();
            solve(&lu, n, &piv, &mut x, 3);
            let want = a.clone().lu().solve(&b).unwrap();
            let got = DMatrix::from_column_slice(n, 3, &x);
            assert!((&got - &want).abs().max() < 1e-10, "n = {n}");
            let mut inv = vec![0.0; n * n];
            inverse(&lu, n, &piv, &mut inv);
            let prod = &a * DMatrix::from_column_slice(n, n, &inv);
            assert!((prod - DMatrix::identity(n, n)).abs().max() < 1e-10);
        }
        // A singular matrix (two equal columns) is refused, and so is a NaN in any place: the
        // elimination carries it to a pivot.
        let mut a = vec![1.0, 2.0, 1.0, 2.0];
        assert!(!factor(&mut a, 2, &mut [0; 2]));
        for k in 0..4 {
            let mut a = vec![1.0, 0.0, 0.0, 1.0];
            a[k] = f64::NAN;
            assert!(!factor(&mut a, 2, &mut [0; 2]), "NaN at {k}");
        }
    }
}
