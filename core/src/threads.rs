//! How many threads the offline computations (identification, fits) may use.
//!
//! `SYNHAND_THREADS=1` runs every one of them on one core (for timings on one core, or beside a
//! real-time process); unset, they use up to the machine's available parallelism. Control steps
//! never spawn threads, whatever this says.

use std::sync::OnceLock;

/// The thread budget: `SYNHAND_THREADS` when it is a positive integer, else the available
/// parallelism (1 when unknown). Read once per process.
pub fn budget() -> usize {
    static BUDGET: OnceLock<usize> = OnceLock::new();
    *BUDGET.get_or_init(|| {
        parse(std::env::var("SYNHAND_THREADS").ok().as_deref())
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
    })
}

fn parse(v: Option<&str>) -> Option<usize> {
    v.and_then(|s| s.trim().parse::<usize>().ok())
        .filter(|&n| n > 0)
}

#[cfg(test)]
mod tests {
    #[test]
    fn only_a_positive_integer_sets_the_budget() {
        assert_eq!(super::parse(Some("1")), Some(1));
        assert_eq!(super::parse(Some(" 4 ")), Some(4));
        assert_eq!(super::parse(Some("0")), None);
        assert_eq!(super::parse(Some("two")), None);
        assert_eq!(super::parse(None), None);
        assert!(super::budget() >= 1);
    }
}
