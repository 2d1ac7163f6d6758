//! Parsers of numeric command-line values, for clap's `value_parser`: a value is checked where
//! it enters, so that no NaN, infinity or out-of-range number reaches a computation (or a
//! message as arithmetic, "cuts inf mm into the palm").

/// A finite number in `[lo, hi]`, in `unit` (the config fields' own check and message).
fn in_range(s: &str, lo: f64, hi: f64, unit: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("expected a number ({unit}), found {s:?}"))?;
    match synhand_core::runtime::range_error(v, lo, hi, unit) {
        None => Ok(v),
        Some(m) => Err(m),
    }
}

/// Any finite number.
pub fn finite(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(v) => Err(format!("expected a finite number, found {v}")),
        Err(_) => Err(format!("expected a number, found {s:?}")),
    }
}

/// A positive finite number (a mass, a length).
pub fn positive(s: &str) -> Result<f64, String> {
    match finite(s)? {
        v if v > 0.0 => Ok(v),
        v => Err(format!("expected a positive number, found {v}")),
    }
}

/// A rate, Hz, as `[pipeline] rate_hz`.
pub fn rate(s: &str) -> Result<f64, String> {
    in_range(s, 1e-3, 1e6, "Hz")
}

/// A duration, seconds.
pub fn seconds(s: &str) -> Result<f64, String> {
    in_range(s, 1e-6, 1e7, "s")
}

/// A duration that may be 0 (off), seconds.
pub fn seconds_or_zero(s: &str) -> Result<f64, String> {
    match finite(s)? {
        0.0 => Ok(0.0),
        _ => in_range(s, 1e-7, 1.0, "s"),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn non_finite_and_out_of_range_values_are_refused() {
        assert!(super::finite("nan").is_err() && super::finite("inf").is_err());
        assert!(super::positive("-1").is_err() && super::positive("0").is_err());
        assert!(super::rate("0")
            .unwrap_err()
            .contains("from 0.001 to 1e6 Hz"));
        assert!(super::seconds("-1").is_err() && super::seconds("nan").is_err());
        assert_eq!(super::seconds_or_zero("0"), Ok(0.0));
        assert_eq!(super::rate(" 500 "), Ok(500.0));
    }
}
