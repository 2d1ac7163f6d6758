//! Identification of Eq. 5 from a record of muscle synergies `ξ` and kinematic synergies `σ`
//! (both at one rate): PO-MOESP for every order from 1 to `max_order`, prediction-error
//! refinement of the candidate orders, the order chosen on validation data; the correlation
//! coefficient of each output on training and test data (the paper's Fig. 4).
//!
//! The record is split by trials, in order: the first 60 % train, the next 20 % validate (order
//! selection), the last 20 % test. Held-out segments start from a state estimated by least
//! squares on their own outputs (the model's `A`, `B`, `C` fixed), as an unknown initial state
//! must be. The validation error is the output error relative to the output variance, averaged
//! over outputs. Orders whose subspace model comes within [`CANDIDATE_FACTOR`] of the best are
//! refined, smallest first; the first whose refined model comes within [`ORDER_TOLERANCE`] of the
//! best error seen so far, and which one more state would improve by less than
//! [`NEXT_ORDER_TOLERANCE`], is chosen. The refinements that rule asks for next (orders `n`,
//! `n + 1`, and `n + 2` beside them) run in parallel on the thread budget
//! ([`synhand_core::threads::budget`]); each gives the same bits on any number of threads and
//! what was refined ahead of need is dropped, so the outcome is that of the sequential rule. (Choosing on the subspace errors alone over-estimated the
//! order on one of five seeded systems: the subspace model of the true order is biased, and a
//! higher order made up for it by more than the noise.)

use crate::lti::{correlations, Lti};
use crate::pem::{refine_on, PemReport};
use crate::subspace::{moesp, IdentError, Projection};
use nalgebra::{DMatrix, DVector};

/// An order is as good as the best when its validation error is within this factor of it.
pub const ORDER_TOLERANCE: f64 = 1.10;
/// Orders whose subspace validation error is within this factor of the best are refined.
pub const CANDIDATE_FACTOR: f64 = 3.0;
/// An order is chosen only if one more state improves its refined validation error by less than
/// this factor.
pub const NEXT_ORDER_TOLERANCE: f64 = 1.05;
/// Block rows of the subspace step.
pub const BLOCK_ROWS: usize = 15;

/// What identification found.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Identified {
    pub model: Lti,
    pub order: usize,
    /// Validation error of the subspace model of each order 1..=max (`NaN`: no stable model).
    pub validation_error: Vec<f64>,
    /// Validation error after refinement, for the orders that were refined.
    pub validation_error_refined: Vec<Option<f64>>,
    /// The subspace step's singular values (the order's evidence).
    pub singular_values: Vec<f64>,
    pub correlation_train: Vec<f64>,
    pub correlation_test: Vec<f64>,
    pub pem: PemReport,
}

/// The initial state that best explains `y` under `u` for a fixed model.
pub fn estimate_x0(model: &Lti, u: &DMatrix<f64>, y: &DMatrix<f64>) -> DVector<f64> {
    let n = model.order();
    let free = model.simulate(&DVector::zeros(n), u);
    let resid = y - free;
    let mut ata = DMatrix::<f64>::zeros(n, n);
    let mut aty = DVector::<f64>::zeros(n);
    let mut ca = model.c.clone();
    for k in 0..u.nrows() {
        ata.gemm_tr(1.0, &ca, &ca, 1.0);
        aty.gemv_tr(1.0, &ca, &resid.row(k).transpose(), 1.0);
        ca = &ca * &model.a;
    }
    for d in 0..n {
        ata[(d, d)] += 1e-12 * (1.0 + ata[(d, d)]);
    }
    ata.cholesky()
        .map(|c| c.solve(&aty))
        .unwrap_or_else(|| DVector::zeros(n))
}

/// The model's outputs on a held-out segment, from its estimated initial state.
pub fn predict(model: &Lti, u: &DMatrix<f64>, y: &DMatrix<f64>) -> DMatrix<f64> {
    model.simulate(&estimate_x0(model, u, y), u)
}

/// Output error relative to each output's variance, averaged over outputs.
pub fn relative_error(pred: &DMatrix<f64>, y: &DMatrix<f64>) -> f64 {
    (0..y.ncols())
        .map(|j| {
            let (a, b) = (pred.column(j), y.column(j));
            let mean = b.mean();
            let var: f64 = b.iter().map(|v| (v - mean).powi(2)).sum();
            let err: f64 = a.iter().zip(b.iter()).map(|(p, q)| (p - q).powi(2)).sum();
            err / var.max(1e-300)
        })
        .sum::<f64>()
        / y.ncols() as f64
}

fn rows(m: &DMatrix<f64>, r: std::ops::Range<usize>) -> DMatrix<f64> {
    m.rows(r.start, r.len()).into_owned()
}

/// Identifies Eq. 5 from `xi` (inputs) and `sigma` (outputs), `trials` equal trials long, at
/// period `dt`. `pem_iterations` bounds the refinement.
pub fn identify(
    xi: &DMatrix<f64>,
    sigma: &DMatrix<f64>,
    trials: usize,
    dt: f64,
    max_order: usize,
    pem_iterations: usize,
) -> Result<Identified, IdentError> {
    if trials < 5 {
        return Err(IdentError::Data(format!(
            "{trials} trials: at least 5 are needed to train, validate and test"
        )));
    }
    let n_total = xi.nrows().min(sigma.nrows());
    let per = n_total / trials;
    let (t_train, t_val) = ((trials * 3) / 5, trials / 5);
    let train = 0..t_train * per;
    let val = train.end..train.end + t_val * per;
    let test = val.end..n_total;
    let (u_tr, y_tr) = (rows(xi, train.clone()), rows(sigma, train));
    let (u_va, y_va) = (rows(xi, val.clone()), rows(sigma, val));
    let (u_te, y_te) = (rows(xi, test.clone()), rows(sigma, test));
    let proj = Projection::new(&u_tr, &y_tr, BLOCK_ROWS)?;
    let mut errors = Vec::with_capacity(max_order);
    let mut models = Vec::with_capacity(max_order);
    let mut job = synhand_core::progress::start("EMG-LTI order selection", max_order as u64);
    for n in 1..=max_order {
        job.tick(n as u64 - 1, &format!("order {n}"));
        match moesp(&proj, n, &u_tr, &y_tr, dt) {
            Ok((m, x0)) if m.is_stable() => {
                errors.push(relative_error(&predict(&m, &u_va, &y_va), &y_va));
                models.push(Some((m, x0)));
            }
            _ => {
                errors.push(f64::NAN);
                models.push(None);
            }
        }
    }
    let best = errors
        .iter()
        .copied()
        .filter(|e| e.is_finite())
        .fold(f64::INFINITY, f64::min);
    if !best.is_finite() {
        return Err(IdentError::Numeric(
            "no order gave a stable subspace model".into(),
        ));
    }
    // Subspace models are biased, so a higher order's can beat the true order's on validation
    // data by more than the noise; after prediction-error refinement the true order reaches the
    // noise floor. Candidates (within CANDIDATE_FACTOR of the best subspace error) are refined
    // smallest first; order n is chosen when its refined error is within ORDER_TOLERANCE of the
    // best error seen and within NEXT_ORDER_TOLERANCE of order n + 1's refined error.
    type Refined = Option<(Lti, DVector<f64>, PemReport, f64)>;
    let mut refined: Vec<Option<Refined>> = vec![None; max_order];
    let candidate = |n: usize| {
        let e = errors[n - 1];
        e.is_finite() && e <= CANDIDATE_FACTOR * best
    };
    let refine_one = |n: usize, threads: usize| {
        let (m0, x0) = models[n - 1].as_ref().expect("a finite error has a model");
        let (model, x0, pem) = refine_on(threads, m0, x0, &u_tr, &y_tr, pem_iterations);
        let e = relative_error(&predict(&model, &u_va, &y_va), &y_va);
        (model, x0, pem, e)
    };
    // Refines those of `orders` not yet refined, in parallel when there are several (the
    // highest order, the longest, first); each refinement's result is the same on any number
    // of threads, so the choice does not depend on the schedule.
    let refine_orders = |orders: &[usize], refined: &mut Vec<Option<Refined>>| {
        let mut jobs = Vec::new();
        for &n in orders {
            if n <= max_order && refined[n - 1].is_none() {
                if candidate(n) {
                    jobs.push(n);
                } else {
                    refined[n - 1] = Some(None);
                }
            }
        }
        jobs.sort_unstable_by(|a, b| b.cmp(a));
        let budget = synhand_core::threads::budget();
        let workers = budget.min(jobs.len());
        if workers <= 1 {
            for &n in &jobs {
                refined[n - 1] = Some(Some(refine_one(n, budget)));
            }
            return;
        }
        let next = std::sync::atomic::AtomicUsize::new(0);
        let done = std::sync::Mutex::new(Vec::with_capacity(jobs.len()));
        std::thread::scope(|scope| {
            for _ in 0..workers {
                scope.spawn(|| loop {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(&n) = jobs.get(i) else { break };
                    let r = refine_one(n, 1);
                    done.lock().expect("a refinement panicked").push((n, r));
                });
            }
        });
        for (n, r) in done.into_inner().expect("a refinement panicked") {
            refined[n - 1] = Some(Some(r));
        }
    };
    let error_of = |n: usize, refined: &Vec<Option<Refined>>| -> Option<f64> {
        refined
            .get(n - 1)
            .and_then(|r| r.as_ref())
            .and_then(|r| r.as_ref().map(|r| r.3))
    };
    let mut chosen = None;
    for n in 1..=max_order {
        // A refined order n needs n + 1's error; n + 2 is refined beside them when work is to be
        // done anyway (the next order's test needs it, and a thread would otherwise wait).
        if refined[n - 1].is_none() && candidate(n) {
            refine_orders(&[n, n + 1, n + 2], &mut refined);
        } else {
            refine_orders(&[n], &mut refined);
        }
        let Some(e) = error_of(n, &refined) else {
            continue;
        };
        if n < max_order && refined[n].is_none() {
            refine_orders(&[n + 1, n + 2], &mut refined);
        }
        let next = if n < max_order {
            error_of(n + 1, &refined)
        } else {
            None
        };
        // over the orders the sequential rule has seen (n + 2 may have been refined ahead)
        let floor = refined[..(n + 1).min(max_order)]
            .iter()
            .flatten()
            .flatten()
            .map(|r| r.3)
            .fold(best, f64::min);
        if e <= ORDER_TOLERANCE * floor && next.is_none_or(|e1| e <= NEXT_ORDER_TOLERANCE * e1) {
            chosen = Some(n);
            break;
        }
    }
    // What was refined ahead of need is left out, as the sequential rule never refined it.
    if let Some(n) = chosen {
        refined.iter_mut().skip(n + 1).for_each(|r| *r = None);
    }
    let refined_errors: Vec<Option<f64>> = refined
        .iter()
        .map(|r| r.as_ref().and_then(|r| r.as_ref().map(|r| r.3)))
        .collect();
    let chosen = chosen.and_then(|n| {
        refined[n - 1]
            .take()
            .flatten()
            .map(|(m, x0, pem, _)| (n, m, x0, pem))
    });
    let Some((order, model, x0, pem)) = chosen else {
        return Err(IdentError::Numeric(
            "no refined model came within the tolerance of the best validation error".into(),
        ));
    };
    let fit_train = model.simulate(&x0, &u_tr);
    Ok(Identified {
        correlation_train: correlations(&fit_train, &y_tr),
        correlation_test: correlations(&predict(&model, &u_te, &y_te), &y_te),
        model,
        order,
        validation_error: errors,
        validation_error_refined: refined_errors,
        singular_values: proj.singular_values.clone(),
        pem,
    })
}
