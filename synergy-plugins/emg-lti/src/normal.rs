//! Normal equations accumulated over chunks of least-squares rows, shared by the subspace
//! step's `B`, `x₀` ([`crate::subspace::b_and_x0`]) and the prediction-error refinement
//! ([`crate::pem`]).

use faer::linalg::matmul::{matmul, triangular};
use faer::{Accum, Mat, MatMut, MatRef, Par};

/// `FᵀF` (lower triangle only: half the flops of the full product) and `Fᵀe`, added to
/// `ftf` and `fte`.
pub(crate) fn accumulate(
    ftf: MatMut<'_, f64>,
    fte: MatMut<'_, f64>,
    f: MatRef<'_, f64>,
    e: MatRef<'_, f64>,
) {
    use triangular::BlockStructure::{Rectangular, TriangularLower};
    triangular::matmul(
        ftf,
        TriangularLower,
        Accum::Add,
        f.transpose(),
        Rectangular,
        f,
        Rectangular,
        1.0,
        Par::Seq,
    );
    matmul(fte, Accum::Add, f.transpose(), e, 1.0, Par::Seq);
}

/// Copies the lower triangle [`accumulate`] filled onto the upper one.
pub(crate) fn mirror_lower(m: &mut Mat<f64>) {
    for c in 0..m.ncols() {
        for r in 0..c {
            m[(r, c)] = m[(c, r)];
        }
    }
}
