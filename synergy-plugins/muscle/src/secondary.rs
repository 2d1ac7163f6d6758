//! The second level (§III-C): five grasp parameters in [0, 1] → 29 muscle activations.
//!
//! Each parameter `P` fills a 29-vector through functions `f_i(P)` kept in a data file
//! (`data/secondary.toml`, documented there) (Eq. 5); the five combine as
//! `m_i = (m_add_i + m_thOpp_i + m_clos_i) · m_nf_i · m_pow_i` (Eq. 6–7), clamped to [0, 1].
//!
//! A contact scheme can name the digits that take part ([`SecondLevel::activations_for`]): the
//! muscles proper to one finger (the file's `[digits]` table) are then involved (`m_nf_i` = 1)
//! when their finger is in the scheme and not at all (0) otherwise. The number-of-fingers
//! parameter counts fingers; a scheme says which, so that "thumb and middle" (the paper's
//! Fig. 3(d)) leaves the index out rather than the middle finger.

use crate::primary::PrimaryError;
use crate::taxonomy::Digit;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The shipped functions.
pub const SHIPPED: &str = include_str!("../data/secondary.toml");
pub const SHIPPED_PATH: &str = "synergy-plugins/muscle/data/secondary.toml";

/// The five parameters, in input order, with what 0 and 1 mean.
pub const PARAMETERS: [(&str, &str); 5] = [
    ("power", "0 = power grasp, 1 = precision grasp"),
    (
        "fingers",
        "0 = the index alone opposes the thumb ... 0.75-1 = all four fingers",
    ),
    (
        "opposition",
        "0 = thumb adducted, 1 = thumb abducted and opposed",
    ),
    ("closure", "0 = hand fully open, 1 = fully closed"),
    ("adduction", "0 = fingers spread, 1 = fingers together"),
];

/// `f(P)`: `scale · g(P)` with `g` one of the forms below.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Function {
    Const(f64),
    /// `offset + scale · P`
    Linear {
        offset: f64,
        scale: f64,
    },
    /// `offset + scale · ramp(a, b)(P)`
    Ramp {
        a: f64,
        b: f64,
        offset: f64,
        scale: f64,
    },
}

impl Function {
    pub fn eval(self, p: f64) -> f64 {
        match self {
            Function::Const(c) => c,
            Function::Linear { offset, scale } => offset + scale * p,
            Function::Ramp {
                a,
                b,
                offset,
                scale,
            } => {
                let r = if b > a {
                    ((p - a) / (b - a)).clamp(0.0, 1.0)
                } else if p >= a {
                    1.0
                } else {
                    0.0
                };
                offset + scale * r
            }
        }
    }

    /// Parses `0.5`, `p`, `1-p`, `ramp(a, b)`, `1-ramp(a, b)`, `c*<form>`, `c+d*p`, `c*(1-p)`.
    pub fn parse(s: &str) -> Result<Self, String> {
        let t: String = s.chars().filter(|c| !c.is_whitespace()).collect();
        let bad = || {
            format!("`{s}`: expected a number, p, 1-p, ramp(a, b), 1-ramp(a, b), c*(...) or c+d*p")
        };
        if let Ok(c) = t.parse::<f64>() {
            return if c.is_finite() {
                Ok(Function::Const(c))
            } else {
                Err(bad())
            };
        }
        // c*(inner) or c*inner
        if let Some((c, rest)) = t.split_once('*') {
            if let Ok(c) = c.parse::<f64>() {
                if rest == "p" {
                    return Ok(Function::Linear {
                        offset: 0.0,
                        scale: c,
                    });
                }
                let inner = rest
                    .strip_prefix('(')
                    .and_then(|r| r.strip_suffix(')'))
                    .unwrap_or(rest);
                return Ok(match Function::parse(inner)? {
                    Function::Const(k) => Function::Const(c * k),
                    Function::Linear { offset, scale } => Function::Linear {
                        offset: c * offset,
                        scale: c * scale,
                    },
                    Function::Ramp {
                        a,
                        b,
                        offset,
                        scale,
                    } => Function::Ramp {
                        a,
                        b,
                        offset: c * offset,
                        scale: c * scale,
                    },
                });
            }
        }
        // c+d*p or c-d*p (also 1-p)
        for (sep, sign) in [('+', 1.0), ('-', -1.0)] {
            if let Some((c, rest)) = t.split_once(sep) {
                if let Ok(c) = c.parse::<f64>() {
                    if rest == "p" {
                        return Ok(Function::Linear {
                            offset: c,
                            scale: sign,
                        });
                    }
                    return Ok(match Function::parse(rest)? {
                        Function::Linear { offset: 0.0, scale } => Function::Linear {
                            offset: c,
                            scale: sign * scale,
                        },
                        Function::Ramp {
                            a,
                            b,
                            offset: 0.0,
                            scale,
                        } => Function::Ramp {
                            a,
                            b,
                            offset: c,
                            scale: sign * scale,
                        },
                        _ => return Err(bad()),
                    });
                }
            }
        }
        if t == "p" {
            return Ok(Function::Linear {
                offset: 0.0,
                scale: 1.0,
            });
        }
        if let Some(args) = t.strip_prefix("ramp(").and_then(|r| r.strip_suffix(')')) {
            let v: Vec<f64> = args.split(',').filter_map(|x| x.parse().ok()).collect();
            if v.len() == 2 && v.iter().all(|x| x.is_finite()) {
                return Ok(Function::Ramp {
                    a: v[0],
                    b: v[1],
                    offset: 0.0,
                    scale: 1.0,
                });
            }
        }
        Err(bad())
    }
}

/// The second level: one function table per parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct SecondLevel {
    pub file: PathBuf,
    pub muscles: Vec<String>,
    /// `tables[k][i]`: parameter `k`'s function for muscle `i`, or `None` (0 or 1, see the file).
    pub tables: [Vec<Option<Function>>; 5],
    /// `digit_of[i]`: the finger muscle `i` is proper to (the `[digits]` table), if any.
    pub digit_of: Vec<Option<Digit>>,
}

/// A bad grasp-parameter vector.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParameterError {
    #[error(
        "expected 5 grasp parameters (power, fingers, opposition, closure, adduction), found {0}"
    )]
    Count(usize),
    #[error("grasp parameter `{name}` = {value}: expected a number in [0, 1] ({meaning})")]
    Range {
        name: &'static str,
        value: f64,
        meaning: &'static str,
    },
}

/// Checks five parameters: each finite and in [0, 1].
pub fn check_parameters(p: &[f64]) -> Result<(), ParameterError> {
    if p.len() != 5 {
        return Err(ParameterError::Count(p.len()));
    }
    for (k, &v) in p.iter().enumerate() {
        if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
            return Err(ParameterError::Range {
                name: PARAMETERS[k].0,
                value: v,
                meaning: PARAMETERS[k].1,
            });
        }
    }
    Ok(())
}

impl SecondLevel {
    pub fn shipped(muscles: &[String]) -> Result<Self, PrimaryError> {
        Self::parse(SHIPPED, Path::new(SHIPPED_PATH), muscles)
    }

    /// Reads a function file for these muscles; `None`: the shipped one.
    pub fn load(path: Option<&Path>, muscles: &[String]) -> Result<Self, PrimaryError> {
        let Some(path) = path else {
            return Self::shipped(muscles);
        };
        let text = synhand_core::output::read_input(path).map_err(|e| PrimaryError {
            file: path.into(),
            line: None,
            message: format!("cannot read it: {e}"),
        })?;
        Self::parse(&text, path, muscles)
    }

    /// Parses a function file for these muscles (the primary level's order).
    pub fn parse(text: &str, file: &Path, muscles: &[String]) -> Result<Self, PrimaryError> {
        let err = |line: Option<usize>, message: String| PrimaryError {
            file: file.into(),
            line,
            message,
        };
        let line_of = |off: usize| text[..off.min(text.len())].matches('\n').count() + 1;
        let mut raw: BTreeMap<String, BTreeMap<String, toml::Spanned<String>>> =
            toml::from_str(text)
                .map_err(|e| err(e.span().map(|s| line_of(s.start)), e.message().to_string()))?;
        let mut tables: [Vec<Option<Function>>; 5] = Default::default();
        for t in tables.iter_mut() {
            *t = vec![None; muscles.len()];
        }
        let mut digit_of = vec![None; muscles.len()];
        for (muscle, d) in raw.remove("digits").unwrap_or_default() {
            let line = Some(line_of(d.span().start));
            let Some(i) = muscles.iter().position(|m| *m == muscle) else {
                return Err(err(line, format!("[digits]: unknown muscle `{muscle}`")));
            };
            digit_of[i] = Some(Digit::from_name(d.get_ref()).ok_or_else(|| {
                err(
                    line,
                    format!(
                        "[digits] {muscle}: `{}` is not a digit; expected thumb, index, middle, ring or little",
                        d.get_ref()
                    ),
                )
            })?);
        }
        for (table, entries) in &raw {
            let Some(k) = PARAMETERS.iter().position(|(n, _)| n == table) else {
                return Err(err(None, format!("unknown table [{table}]; the tables are the parameters power, fingers, opposition, closure, adduction, and digits")));
            };
            for (muscle, f) in entries {
                let line = Some(line_of(f.span().start));
                let Some(i) = muscles.iter().position(|m| m == muscle) else {
                    return Err(err(line, format!("[{table}]: unknown muscle `{muscle}`")));
                };
                let func = Function::parse(f.get_ref())
                    .map_err(|m| err(line, format!("[{table}] {muscle}: {m}")))?;
                tables[k][i] = Some(func);
            }
        }
        Ok(Self {
            file: file.into(),
            muscles: muscles.to_vec(),
            tables,
            digit_of,
        })
    }

    /// Eq. 5–7: the 29 activations of five parameters (checked: an error names a bad one).
    pub fn activations(&self, p: &[f64], out: &mut [f64]) -> Result<(), ParameterError> {
        self.activations_for(p, None, out)
    }

    /// Eq. 5–7 with the digits of a contact scheme: a muscle proper to one finger (`[digits]`)
    /// is involved (`m_nf` = 1) if its finger is in `digits` and not at all (0) if not; the
    /// other muscles follow the fingers parameter. `None`: no scheme, as [`Self::activations`].
    pub fn activations_for(
        &self,
        p: &[f64],
        digits: Option<&[Digit]>,
        out: &mut [f64],
    ) -> Result<(), ParameterError> {
        check_parameters(p)?;
        let f = |k: usize, i: usize, unlisted: f64| {
            self.tables[k][i].map(|f| f.eval(p[k])).unwrap_or(unlisted)
        };
        for (i, o) in out.iter_mut().enumerate().take(self.muscles.len()) {
            let nf = match (digits, self.digit_of[i]) {
                (Some(set), Some(d)) => f64::from(u8::from(set.contains(&d))),
                _ => f(1, i, 1.0),
            };
            let (pow, opp, clos, add) = (f(0, i, 1.0), f(2, i, 0.0), f(3, i, 0.0), f(4, i, 0.0));
            *o = ((add + opp + clos) * nf * pow).clamp(0.0, 1.0);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::primary::PrimaryConstraints;

    #[test]
    fn functions_parse_and_evaluate() {
        for (s, p, want) in [
            ("p", 0.3, 0.3),
            ("1-p", 0.3, 0.7),
            ("0.5", 0.9, 0.5),
            ("0.5*p", 0.5, 0.25),
            ("0.5*(1-p)", 0.2, 0.4),
            ("1-0.5*p", 0.5, 0.75),
            ("0.6+0.4*p", 0.5, 0.8),
            ("ramp(0.25, 0.5)", 0.375, 0.5),
            ("ramp(0.25, 0.5)", 0.1, 0.0),
            ("1-ramp(0, 0.5)", 1.0, 0.0),
        ] {
            let f = Function::parse(s).unwrap();
            assert!(
                (f.eval(p) - want).abs() < 1e-12,
                "{s} at {p}: {}",
                f.eval(p)
            );
        }
        assert!(Function::parse("sqrt(p)").is_err());
    }

    #[test]
    fn equation_7_combines_the_five_vectors() {
        let c = PrimaryConstraints::shipped().unwrap();
        let s = SecondLevel::shipped(&c.muscles).unwrap();
        let mut a = vec![0.0; 29];
        let p = [0.4, 1.0, 0.2, 0.7, 0.3];
        s.activations(&p, &mut a).unwrap();
        let fds = c.muscles.iter().position(|m| m == "fds").unwrap();
        // fds: (add 0 + opp 0 + clos p_c) * nf 1 * pow (1 - p_pow)
        assert!((a[fds] - 0.7 * (1.0 - 0.4)).abs() < 1e-12);
        let ip3 = c.muscles.iter().position(|m| m == "ip3").unwrap();
        // ip3: (add p_a) * nf ramp(0.25, 0.5)(1.0) = 1 * pow 1
        assert!((a[ip3] - 0.3).abs() < 1e-12);
        assert!(a.iter().all(|v| (0.0..=1.0).contains(v)));
    }

    #[test]
    fn bad_parameters_are_named() {
        let c = PrimaryConstraints::shipped().unwrap();
        let s = SecondLevel::shipped(&c.muscles).unwrap();
        let mut a = vec![0.0; 29];
        let e = s
            .activations(&[0.0, 0.0, 1.2, 0.0, 0.0], &mut a)
            .unwrap_err();
        assert!(e.to_string().contains("`opposition` = 1.2"), "{e}");
        let e = s
            .activations(&[0.0, f64::NAN, 0.0, 0.0, 0.0], &mut a)
            .unwrap_err();
        assert!(e.to_string().contains("`fingers` = NaN"), "{e}");
        assert_eq!(
            s.activations(&[0.0; 4], &mut a).unwrap_err(),
            ParameterError::Count(4)
        );
    }

    #[test]
    fn closure_closes_and_opening_extends() {
        let c = PrimaryConstraints::shipped().unwrap();
        let m = c.solve().unwrap();
        let s = SecondLevel::shipped(&c.muscles).unwrap();
        let (mut a, mut q) = (vec![0.0; 29], vec![0.0; 22]);
        let ipip = c.dofs.iter().position(|d| d.name == "IPIP").unwrap();
        let imcp = c.dofs.iter().position(|d| d.name == "IMCP").unwrap();
        s.activations(&[0.0, 1.0, 0.5, 1.0, 0.5], &mut a).unwrap();
        m.posture(&c, &a, &mut q);
        let closed = (q[imcp], q[ipip]);
        s.activations(&[0.0, 1.0, 0.5, 0.0, 0.5], &mut a).unwrap();
        m.posture(&c, &a, &mut q);
        let open = (q[imcp], q[ipip]);
        assert!(
            closed.0 > open.0 + 0.5 && closed.1 > open.1 + 0.5,
            "closed {closed:?} open {open:?}"
        );
        // Open: the extensors balance what the interossei's MCP flexion adds (within ~6 deg).
        assert!(open.0 < 0.1 && open.1 < 0.05, "open hand {open:?}");
    }

    #[test]
    fn bad_function_files_name_the_line() {
        let muscles: Vec<String> = ["fds", "ed"].iter().map(|s| s.to_string()).collect();
        let e = SecondLevel::parse(
            "[closure]\nfds = \"p\"\ned = \"p^2\"\n",
            Path::new("s.toml"),
            &muscles,
        )
        .unwrap_err();
        assert_eq!(e.line, Some(3));
        let e = SecondLevel::parse("[closing]\nfds = \"p\"\n", Path::new("s.toml"), &muscles)
            .unwrap_err();
        assert!(e.message.contains("unknown table [closing]"), "{e}");
        let e = SecondLevel::parse("[digits]\nfds = \"pinky\"\n", Path::new("s.toml"), &muscles)
            .unwrap_err();
        assert_eq!(e.line, Some(2));
        assert!(e.message.contains("`pinky` is not a digit"), "{e}");
    }

    #[test]
    fn a_contact_scheme_involves_the_muscles_of_the_fingers_it_names() {
        let muscles: Vec<String> = ["fds", "l1", "l2"].iter().map(|s| s.to_string()).collect();
        let s = SecondLevel::parse(
            "[closure]\nfds = \"p\"\nl1 = \"p\"\nl2 = \"p\"\n[fingers]\nl2 = \"ramp(0, 0.25)\"\n[digits]\nl1 = \"index\"\nl2 = \"middle\"\n",
            Path::new("s.toml"),
            &muscles,
        )
        .unwrap();
        let p = [0.0, 0.0, 0.0, 1.0, 0.0];
        let mut a = [0.0; 3];
        s.activations(&p, &mut a).unwrap();
        assert_eq!(a, [1.0, 1.0, 0.0], "fingers = 0: the index alone");
        s.activations_for(&p, Some(&[Digit::Thumb, Digit::Middle]), &mut a)
            .unwrap();
        assert_eq!(
            a,
            [1.0, 0.0, 1.0],
            "thumb + middle: the middle in, the index out"
        );
    }
}
