//! EMG conditioning (the paper's §II-A): band-pass 20–450 Hz, full-wave rectification, a
//! fourth-order Butterworth low-pass at 8 Hz, and resampling through an order-24 FIR
//! anti-aliasing low-pass at 100 Hz. Every filter is designed here, in code.
//!
//! IIR filters are cascades of second-order sections ([`Sos`]); a Butterworth of even order `N`
//! at cut-off `f_c` is `N/2` sections with `Q_k = 1 / (2 sin((2k + 1)π / 2N))`, each the bilinear
//! transform of its analog section pre-warped at `f_c`, so the digital filter is exactly −3 dB at
//! `f_c` and maximally flat. The band-pass is a fourth-order high-pass at 20 Hz cascaded with a
//! fourth-order low-pass at 450 Hz. The FIR is a Hamming-windowed sinc with unit gain at DC.
//! Filtering one sample allocates nothing.

use std::f64::consts::PI;

/// One second-order section `(b0 + b1 z⁻¹ + b2 z⁻²) / (1 + a1 z⁻¹ + a2 z⁻²)`, direct form II
/// transposed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Biquad {
    pub b: [f64; 3],
    pub a: [f64; 2],
    s: [f64; 2],
}

impl Biquad {
    fn new(b: [f64; 3], a0: f64, a: [f64; 2]) -> Self {
        Self {
            b: b.map(|x| x / a0),
            a: a.map(|x| x / a0),
            s: [0.0; 2],
        }
    }

    /// The bilinear (pre-warped) Butterworth low-pass section at `fc` with quality `q`.
    pub fn low_pass(fc: f64, fs: f64, q: f64) -> Self {
        let w0 = 2.0 * PI * fc / fs;
        let (c, al) = (w0.cos(), w0.sin() / (2.0 * q));
        Self::new(
            [(1.0 - c) / 2.0, 1.0 - c, (1.0 - c) / 2.0],
            1.0 + al,
            [-2.0 * c, 1.0 - al],
        )
    }

    /// The high-pass counterpart.
    pub fn high_pass(fc: f64, fs: f64, q: f64) -> Self {
        let w0 = 2.0 * PI * fc / fs;
        let (c, al) = (w0.cos(), w0.sin() / (2.0 * q));
        Self::new(
            [(1.0 + c) / 2.0, -(1.0 + c), (1.0 + c) / 2.0],
            1.0 + al,
            [-2.0 * c, 1.0 - al],
        )
    }

    #[inline]
    pub fn process(&mut self, x: f64) -> f64 {
        let y = self.b[0] * x + self.s[0];
        self.s[0] = self.b[1] * x - self.a[0] * y + self.s[1];
        self.s[1] = self.b[2] * x - self.a[1] * y;
        y
    }

    /// `H(e^{jω})` as (re, im) at `f` Hz.
    fn response(&self, f: f64, fs: f64) -> (f64, f64) {
        let w = 2.0 * PI * f / fs;
        // z⁻¹ = e^{−jω}
        let (c1, s1, c2, s2) = (w.cos(), -w.sin(), (2.0 * w).cos(), -(2.0 * w).sin());
        let num = (
            self.b[0] + self.b[1] * c1 + self.b[2] * c2,
            self.b[1] * s1 + self.b[2] * s2,
        );
        let den = (
            1.0 + self.a[0] * c1 + self.a[1] * c2,
            self.a[0] * s1 + self.a[1] * s2,
        );
        let d = den.0 * den.0 + den.1 * den.1;
        (
            (num.0 * den.0 + num.1 * den.1) / d,
            (num.1 * den.0 - num.0 * den.1) / d,
        )
    }
}

/// A cascade of second-order sections.
#[derive(Debug, Clone, PartialEq)]
pub struct Sos {
    pub sections: Vec<Biquad>,
    pub fs: f64,
}

/// Why a filter cannot be designed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FilterError {
    #[error("{what}: cut-off {fc} Hz must lie strictly between 0 and the Nyquist frequency {} Hz (sampling at {fs} Hz)", fs / 2.0)]
    CutOff {
        what: &'static str,
        fc: f64,
        fs: f64,
    },
    #[error("{what}: order {order} must be even and at least 2")]
    Order { what: &'static str, order: usize },
}

fn check(what: &'static str, fc: f64, fs: f64, order: usize) -> Result<(), FilterError> {
    if !(fs.is_finite() && fc.is_finite() && fc > 0.0 && fc < fs / 2.0) {
        return Err(FilterError::CutOff { what, fc, fs });
    }
    if order < 2 || !order.is_multiple_of(2) {
        return Err(FilterError::Order { what, order });
    }
    Ok(())
}

fn butterworth_q(order: usize) -> impl Iterator<Item = f64> {
    (0..order / 2).map(move |k| 1.0 / (2.0 * ((2 * k + 1) as f64 * PI / (2 * order) as f64).sin()))
}

impl Sos {
    /// A Butterworth low-pass of even `order` at `fc` Hz.
    pub fn butterworth_low_pass(order: usize, fc: f64, fs: f64) -> Result<Self, FilterError> {
        check("low-pass", fc, fs, order)?;
        Ok(Self {
            sections: butterworth_q(order)
                .map(|q| Biquad::low_pass(fc, fs, q))
                .collect(),
            fs,
        })
    }

    /// A Butterworth high-pass of even `order` at `fc` Hz.
    pub fn butterworth_high_pass(order: usize, fc: f64, fs: f64) -> Result<Self, FilterError> {
        check("high-pass", fc, fs, order)?;
        Ok(Self {
            sections: butterworth_q(order)
                .map(|q| Biquad::high_pass(fc, fs, q))
                .collect(),
            fs,
        })
    }

    /// A band-pass: a Butterworth high-pass at `lo` cascaded with a low-pass at `hi`, each of
    /// `order`.
    pub fn band_pass(order: usize, lo: f64, hi: f64, fs: f64) -> Result<Self, FilterError> {
        let mut s = Self::butterworth_high_pass(order, lo, fs)?;
        s.sections
            .extend(Self::butterworth_low_pass(order, hi, fs)?.sections);
        Ok(s)
    }

    #[inline]
    pub fn process(&mut self, x: f64) -> f64 {
        self.sections.iter_mut().fold(x, |v, s| s.process(v))
    }

    /// `|H|` at `f` Hz.
    pub fn gain(&self, f: f64) -> f64 {
        let (mut re, mut im) = (1.0, 0.0);
        for s in &self.sections {
            let (a, b) = s.response(f, self.fs);
            (re, im) = (re * a - im * b, re * b + im * a);
        }
        (re * re + im * im).sqrt()
    }

    /// Clears the state.
    pub fn reset(&mut self) {
        for s in &mut self.sections {
            s.s = [0.0; 2];
        }
    }
}

/// A linear-phase FIR low-pass: a Hamming-windowed sinc of `order + 1` taps with unit DC gain.
#[derive(Debug, Clone, PartialEq)]
pub struct Fir {
    pub taps: Vec<f64>,
    pub fs: f64,
    history: Vec<f64>,
    at: usize,
}

impl Fir {
    pub fn low_pass(order: usize, fc: f64, fs: f64) -> Result<Self, FilterError> {
        if !(fs.is_finite() && fc.is_finite() && fc > 0.0 && fc < fs / 2.0) {
            return Err(FilterError::CutOff {
                what: "FIR low-pass",
                fc,
                fs,
            });
        }
        if order == 0 {
            return Err(FilterError::Order {
                what: "FIR low-pass",
                order,
            });
        }
        let m = order as f64;
        let wc = 2.0 * fc / fs; // normalised to Nyquist
        let mut taps: Vec<f64> = (0..=order)
            .map(|k| {
                let t = k as f64 - m / 2.0;
                let sinc = if t == 0.0 {
                    wc
                } else {
                    (PI * wc * t).sin() / (PI * t)
                };
                sinc * (0.54 - 0.46 * (2.0 * PI * k as f64 / m).cos())
            })
            .collect();
        let sum: f64 = taps.iter().sum();
        for t in &mut taps {
            *t /= sum;
        }
        Ok(Self {
            history: vec![0.0; taps.len()],
            taps,
            fs,
            at: 0,
        })
    }

    #[inline]
    pub fn process(&mut self, x: f64) -> f64 {
        let n = self.taps.len();
        self.history[self.at] = x;
        let mut y = 0.0;
        for (k, t) in self.taps.iter().enumerate() {
            y += t * self.history[(self.at + n - k) % n];
        }
        self.at = (self.at + 1) % n;
        y
    }

    /// `|H|` at `f` Hz.
    pub fn gain(&self, f: f64) -> f64 {
        let w = 2.0 * PI * f / self.fs;
        let (re, im) = self
            .taps
            .iter()
            .enumerate()
            .fold((0.0, 0.0), |(r, i), (k, t)| {
                (r + t * (w * k as f64).cos(), i - t * (w * k as f64).sin())
            });
        (re * re + im * im).sqrt()
    }

    /// Clears the history.
    pub fn reset(&mut self) {
        self.history.fill(0.0);
        self.at = 0;
    }

    /// Delay in samples (linear phase).
    pub fn delay(&self) -> f64 {
        (self.taps.len() - 1) as f64 / 2.0
    }
}

/// The paper's EMG conditioning of one channel sampled at `fs` (≥ 1 kHz): band-pass 20–450 Hz,
/// full-wave rectification, fourth-order Butterworth low-pass at 8 Hz. Gives the activation
/// envelope.
#[derive(Debug, Clone, PartialEq)]
pub struct EmgConditioner {
    band: Sos,
    envelope: Sos,
}

/// The band-pass and envelope cut-offs, Hz.
pub const BAND: (f64, f64) = (20.0, 450.0);
pub const ENVELOPE_HZ: f64 = 8.0;

impl EmgConditioner {
    pub fn new(fs: f64) -> Result<Self, FilterError> {
        Ok(Self {
            band: Sos::band_pass(4, BAND.0, BAND.1, fs)?,
            envelope: Sos::butterworth_low_pass(4, ENVELOPE_HZ, fs)?,
        })
    }

    #[inline]
    pub fn process(&mut self, raw: f64) -> f64 {
        self.envelope.process(self.band.process(raw).abs())
    }

    pub fn reset(&mut self) {
        self.band.reset();
        self.envelope.reset();
    }
}

/// Resamples a record from `fs_in` to `fs_out` through the order-24, 100 Hz FIR anti-aliasing
/// low-pass: linear interpolation onto the output grid, filtered at the higher of the two rates
/// (before decimating, after interpolating), with the filter's delay removed.
pub fn resample(x: &[f64], fs_in: f64, fs_out: f64) -> Result<Vec<f64>, FilterError> {
    const ORDER: usize = 24;
    const CUT: f64 = 100.0;
    let ratio = fs_out / fs_in;
    let n_out = ((x.len() as f64 - 1.0) * ratio).floor() as usize + 1;
    let interp = |v: &[f64], t: f64| {
        let i = (t.floor() as usize).min(v.len().saturating_sub(2));
        let f = t - i as f64;
        v[i] * (1.0 - f) + v.get(i + 1).copied().unwrap_or(v[i]) * f
    };
    let filt = |v: &[f64], fs: f64| -> Result<Vec<f64>, FilterError> {
        let cut = CUT.min(0.45 * fs);
        let mut fir = Fir::low_pass(ORDER, cut, fs)?;
        let d = fir.delay() as usize;
        // Pre-fill with the first sample, run past the end by the delay, drop the delay.
        for _ in 0..ORDER {
            fir.process(v[0]);
        }
        let mut out: Vec<f64> = v.iter().map(|&s| fir.process(s)).collect();
        let last = *v.last().unwrap_or(&0.0);
        out.extend((0..d).map(|_| fir.process(last)));
        Ok(out[d..].to_vec())
    };
    if x.is_empty() {
        return Ok(vec![]);
    }
    if ratio >= 1.0 {
        let up: Vec<f64> = (0..n_out).map(|k| interp(x, k as f64 / ratio)).collect();
        filt(&up, fs_out)
    } else {
        let f = filt(x, fs_in)?;
        Ok((0..n_out).map(|k| interp(&f, k as f64 / ratio)).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn db(g: f64) -> f64 {
        20.0 * g.log10()
    }

    #[test]
    fn butterworth_low_pass_is_minus_3_db_at_cut_off_and_rolls_off_at_80_db_per_decade() {
        let f = Sos::butterworth_low_pass(4, 8.0, 1000.0).unwrap();
        assert!((f.gain(0.0) - 1.0).abs() < 1e-12);
        assert!(
            (db(f.gain(8.0)) + 3.0103).abs() < 0.01,
            "{}",
            db(f.gain(8.0))
        );
        // An analog 4th-order Butterworth is −80 dB/decade: at 80 Hz about −80 dB.
        let g80 = db(f.gain(80.0));
        assert!((g80 + 80.0).abs() < 1.5, "{g80}");
        // Maximally flat: within 0.01 dB up to a quarter of the cut-off.
        assert!(db(f.gain(2.0)).abs() < 0.01);
    }

    #[test]
    fn the_band_pass_passes_20_to_450_hz() {
        let f = Sos::band_pass(4, 20.0, 450.0, 1000.0).unwrap();
        assert!((db(f.gain(20.0)) + 3.0).abs() < 0.1, "{}", db(f.gain(20.0)));
        assert!(
            (db(f.gain(450.0)) + 3.0).abs() < 0.1,
            "{}",
            db(f.gain(450.0))
        );
        assert!(db(f.gain(100.0)).abs() < 0.05);
        assert!(
            db(f.gain(2.0)) < -75.0,
            "drift removed: {}",
            db(f.gain(2.0))
        );
        assert!(db(f.gain(0.1)) < -150.0);
    }

    #[test]
    fn filtering_a_sine_gives_its_designed_gain() {
        let (fs, f0) = (1000.0, 8.0);
        let mut lp = Sos::butterworth_low_pass(4, 8.0, fs).unwrap();
        let y: Vec<f64> = (0..4000)
            .map(|k| lp.process((2.0 * PI * f0 * k as f64 / fs).sin()))
            .collect();
        let peak = y[3000..].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(
            (peak - lp.gain(f0)).abs() < 2e-3,
            "{peak} vs {}",
            lp.gain(f0)
        );
    }

    #[test]
    fn the_fir_has_unit_dc_gain_and_stops_above_its_cut_off() {
        let f = Fir::low_pass(24, 100.0, 1000.0).unwrap();
        assert_eq!(f.taps.len(), 25);
        assert!((f.gain(0.0) - 1.0).abs() < 1e-12);
        assert!(f.gain(20.0) > 0.97);
        let g = f.gain(100.0);
        assert!((0.4..0.65).contains(&g), "about −6 dB at the cut-off: {g}");
        assert!(db(f.gain(250.0)) < -40.0, "{}", db(f.gain(250.0)));
        // Symmetric taps: linear phase.
        for k in 0..12 {
            assert!((f.taps[k] - f.taps[24 - k]).abs() < 1e-15);
        }
    }

    #[test]
    fn resampling_keeps_a_slow_signal() {
        let fs_in = 90.0;
        let x: Vec<f64> = (0..180)
            .map(|k| (2.0 * PI * 1.0 * k as f64 / fs_in).sin())
            .collect();
        let y = resample(&x, fs_in, 1000.0).unwrap();
        assert_eq!(y.len(), ((179.0 / 90.0) * 1000.0) as usize + 1);
        for (k, v) in y.iter().enumerate().skip(50).take(1800) {
            let t = k as f64 / 1000.0;
            assert!((v - (2.0 * PI * t).sin()).abs() < 0.01, "{k}: {v}");
        }
        let down = resample(&y, 1000.0, 100.0).unwrap();
        for (k, v) in down.iter().enumerate().skip(5).take(180) {
            assert!(
                (v - (2.0 * PI * k as f64 / 100.0).sin()).abs() < 0.01,
                "{k}: {v}"
            );
        }
    }

    #[test]
    fn bad_designs_are_named() {
        let e = Sos::butterworth_low_pass(4, 600.0, 1000.0).unwrap_err();
        assert!(e.to_string().contains("cut-off 600 Hz"), "{e}");
        assert!(Sos::butterworth_low_pass(3, 8.0, 1000.0).is_err());
        assert!(
            EmgConditioner::new(500.0).is_err(),
            "450 Hz needs fs > 900 Hz"
        );
    }
}
