//! Helpers shared by synhand's cross-crate tests.

use nalgebra::Point3;
use std::sync::Arc;
use synhand_core::{HandKinematics, Section, SectionKind};

/// Every shipped hand with geometry, built from the default registry.
pub fn geometric_hands() -> Vec<(String, Arc<dyn HandKinematics>)> {
    let reg = synhand::registry();
    [
        "allegro",
        "leap",
        "shadow",
        "dclaw",
        "barrett",
        "dexmart",
        "paradigmatic",
        "dlr-hit2",
        "modular",
    ]
    .iter()
    .map(|n| {
        (
            n.to_string(),
            reg.build_hand(&Section::named(SectionKind::Source, n))
                .unwrap(),
        )
    })
    .collect()
}

/// A deterministic pseudo-random configuration inside the hand's limits (unbounded ones in ±1).
pub fn sample_configuration(hand: &dyn HandKinematics, seed: u64) -> Vec<f64> {
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    hand.actuators()
        .iter()
        .map(|a| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = (s >> 11) as f64 / (1u64 << 53) as f64;
            let lo = a.limits[0].max(-1.0);
            let hi = a.limits[1].min(1.0);
            lo + u * (hi - lo)
        })
        .collect()
}

/// Largest |analytic − central difference| over the Jacobian at `q` (step `h`).
pub fn jacobian_fd_error(hand: &dyn HandKinematics, q: &[f64], h: f64) -> f64 {
    let n = hand.n_actuators();
    let np = hand.reference_points().len();
    let mut j = faer::Mat::zeros(3 * np, n);
    hand.reference_jacobian(q, j.as_mut()).unwrap();
    let mut worst: f64 = 0.0;
    let mut plus = vec![Point3::origin(); np];
    let mut minus = vec![Point3::origin(); np];
    for c in 0..n {
        let mut qp = q.to_vec();
        let mut qm = q.to_vec();
        qp[c] += h;
        qm[c] -= h;
        hand.reference_positions(&qp, &mut plus).unwrap();
        hand.reference_positions(&qm, &mut minus).unwrap();
        for p in 0..np {
            for k in 0..3 {
                let fd = (plus[p][k] - minus[p][k]) / (2.0 * h);
                worst = worst.max((fd - j[(3 * p + k, c)]).abs());
            }
        }
    }
    worst
}

/// A global allocator that counts the allocations of the current thread only (tests run in
/// parallel threads), for the tests that check a control step allocates nothing. A test binary
/// installs it with `#[global_allocator] static GLOBAL: CountingAlloc = CountingAlloc;` and reads
/// [`thread_allocations`].
pub struct CountingAlloc;

thread_local! {
    static ALLOCS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

fn bump() {
    let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
}

/// Allocations (and reallocations) made so far by this thread.
pub fn thread_allocations() -> usize {
    ALLOCS.with(|c| c.get())
}

unsafe impl std::alloc::GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, l: std::alloc::Layout) -> *mut u8 {
        bump();
        std::alloc::System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: std::alloc::Layout) {
        std::alloc::System.dealloc(p, l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: std::alloc::Layout, n: usize) -> *mut u8 {
        bump();
        std::alloc::System.realloc(p, l, n)
    }
}
