//! The first level (§III-B): the primary synergy matrix `M` (22 DoFs × 29 muscles), solved from
//! an editable constraint set by linear programming.
//!
//! The constraint file (`data/primary.toml`, documented there) gives:
//! - Table I: for each DoF, its range and its terms (`-A1 epb -B1 apb +C1 op`): which muscle
//!   acts, with which sign, through which named coefficient. Every coefficient is ≥
//!   `min_coefficient_deg` (a muscle in Table I does act).
//! - `[[equal]]`: coefficients that are equal (a muscle acting alike across fingers, Eq. 1–2).
//! - `[[greater]]`: `a > b`, solved as `a ≥ b + margin` (Eq. 3, and one muscle's main DoF).
//! - `[[at_least]]`: `a ≥ value`, in degrees or as `half-range <DoF>` (Eq. 4).
//! - `coverage = true`: from rest (q = 0), the positive terms alone reach each DoF's upper limit
//!   and the negative terms alone its lower limit, with every activation at 1.
//!
//! The LP (`microlp`, a maintained pure-Rust simplex solver) picks, among the coefficients that
//! satisfy every constraint, those that share each DoF's range most evenly among its muscles
//! (`objective = "balanced"`, see [`Objective`]), or the smallest sum (`"minimum-sum"`). [`PrimarySolution`] reports
//! each constraint's slack and which ones bind.

use serde::Deserialize;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// The shipped constraint set.
pub const SHIPPED: &str = include_str!("../data/primary.toml");
/// Where it lives in the repository (for messages).
pub const SHIPPED_PATH: &str = "synergy-plugins/muscle/data/primary.toml";

/// An error in a constraint file, or an infeasible set.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{}: {message}", file.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
pub struct PrimaryError {
    pub file: PathBuf,
    pub line: Option<usize>,
    pub message: String,
}

/// One term of a DoF's equation: `sign · coefficient · muscle`.
#[derive(Debug, Clone, PartialEq)]
pub struct Term {
    /// Index into [`PrimaryConstraints::coefficients`].
    pub coefficient: usize,
    /// Index into [`PrimaryConstraints::muscles`].
    pub muscle: usize,
    /// +1 (flexion, adduction) or −1 (extension, abduction).
    pub sign: f64,
}

/// One DoF of the model hand.
#[derive(Debug, Clone, PartialEq)]
pub struct Dof {
    pub name: String,
    /// `[lower, upper]`, radians.
    pub range: [f64; 2],
    pub terms: Vec<Term>,
}

/// What a constraint says, for reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ConstraintKind {
    Equal,
    Greater,
    AtLeast,
    CoverUpper,
    CoverLower,
}

/// `Σ terms (≥ | =) rhs`.
#[derive(Debug, Clone, PartialEq)]
pub struct Constraint {
    pub kind: ConstraintKind,
    /// E.g. `A1 > B1 + margin (epb is the main extensor of the TCMC (Eq. 3))`.
    pub label: String,
    pub terms: Vec<(usize, f64)>,
    pub equality: bool,
    pub rhs: f64,
}

/// A parsed constraint set.
#[derive(Debug, Clone, PartialEq)]
pub struct PrimaryConstraints {
    pub file: PathBuf,
    pub muscles: Vec<String>,
    pub dofs: Vec<Dof>,
    /// Coefficient names (A1 … G22), in order of appearance.
    pub coefficients: Vec<String>,
    /// Lower bound of every coefficient, radians.
    pub min_coefficient: f64,
    pub margin: f64,
    pub constraints: Vec<Constraint>,
    pub objective: Objective,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPrimary {
    muscles: Vec<Spanned<String>>,
    margin_deg: f64,
    min_coefficient_deg: f64,
    dof: Vec<RawDof>,
    #[serde(default)]
    equal: Vec<RawEqual>,
    #[serde(default)]
    greater: Vec<RawGreater>,
    #[serde(default)]
    at_least: Vec<RawAtLeast>,
    #[serde(default)]
    coverage: bool,
    #[serde(default)]
    objective: Objective,
}

/// What the LP optimises among the coefficients that satisfy every constraint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Objective {
    /// Minimise, for each DoF, the largest coefficient of its flexing muscles and of its
    /// extending muscles (plus 1 % of the sum of all coefficients): the muscles of a DoF share
    /// its range as evenly as the orderings allow, as the anatomy suggests.
    #[default]
    Balanced,
    /// Minimise the sum of all coefficients: the weakest model; it tends to give one muscle of a
    /// DoF all of the range and the others their minimum.
    MinimumSum,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDof {
    name: Spanned<String>,
    range_deg: Spanned<[f64; 2]>,
    terms: Spanned<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEqual {
    why: String,
    coefficients: Spanned<Vec<Spanned<String>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGreater {
    why: String,
    greater: Spanned<Vec<Spanned<String>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAtLeast {
    why: String,
    coefficient: Spanned<String>,
    value: Spanned<toml::Value>,
}

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

impl PrimaryConstraints {
    /// The shipped set.
    pub fn shipped() -> Result<Self, PrimaryError> {
        Self::parse(SHIPPED, Path::new(SHIPPED_PATH))
    }

    /// Reads a constraint file.
    pub fn load(path: &Path) -> Result<Self, PrimaryError> {
        let text = synhand_core::output::read_input(path).map_err(|e| PrimaryError {
            file: path.into(),
            line: None,
            message: format!("cannot read it: {e}"),
        })?;
        Self::parse(&text, path)
    }

    /// Parses constraint text; `file` names it in errors.
    pub fn parse(text: &str, file: &Path) -> Result<Self, PrimaryError> {
        let at = |offset: usize, message: String| PrimaryError {
            file: file.into(),
            line: Some(line_of(text, offset)),
            message,
        };
        let raw: RawPrimary = toml::from_str(text).map_err(|e| PrimaryError {
            file: file.into(),
            line: e.span().map(|s| line_of(text, s.start)),
            message: e.message().to_string(),
        })?;
        let deg = std::f64::consts::PI / 180.0;
        for (name, v) in [
            ("margin_deg", raw.margin_deg),
            ("min_coefficient_deg", raw.min_coefficient_deg),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(PrimaryError {
                    file: file.into(),
                    line: None,
                    message: format!("{name}: expected a finite value >= 0, found {v}"),
                });
            }
        }
        let mut muscles: Vec<String> = Vec::new();
        for m in &raw.muscles {
            if muscles.contains(m.get_ref()) {
                return Err(at(
                    m.span().start,
                    format!("muscle `{}` is listed twice", m.get_ref()),
                ));
            }
            muscles.push(m.get_ref().clone());
        }
        let mut coefficients: Vec<String> = Vec::new();
        let mut dofs = Vec::new();
        for d in &raw.dof {
            let [lo, hi] = *d.range_deg.get_ref();
            if !(lo.is_finite() && hi.is_finite() && lo <= 0.0 && 0.0 <= hi && lo < hi) {
                return Err(at(
                    d.range_deg.span().start,
                    format!(
                        "DoF `{}`: range_deg must be finite with lower <= 0 <= upper (the rest posture is 0), found [{lo}, {hi}]",
                        d.name.get_ref()
                    ),
                ));
            }
            let mut terms = Vec::new();
            let words: Vec<&str> = d.terms.get_ref().split_whitespace().collect();
            if words.is_empty() || words.len() % 2 != 0 {
                return Err(at(
                    d.terms.span().start,
                    format!(
                        "DoF `{}`: terms must be pairs like `-A1 epb +C1 op`",
                        d.name.get_ref()
                    ),
                ));
            }
            for pair in words.chunks(2) {
                let (sc, muscle) = (pair[0], pair[1]);
                let (sign, coef) = match sc.split_at(1) {
                    ("+", c) if !c.is_empty() => (1.0, c),
                    ("-", c) if !c.is_empty() => (-1.0, c),
                    _ => {
                        return Err(at(
                            d.terms.span().start,
                            format!(
                            "DoF `{}`: `{sc}` must be a signed coefficient name such as -A1 or +C1",
                            d.name.get_ref()
                        ),
                        ))
                    }
                };
                let Some(mi) = muscles.iter().position(|m| m == muscle) else {
                    return Err(at(
                        d.terms.span().start,
                        format!(
                            "DoF `{}`: unknown muscle `{muscle}` (the muscles are {muscles:?})",
                            d.name.get_ref()
                        ),
                    ));
                };
                if coefficients.iter().any(|c| c == coef) {
                    return Err(at(
                        d.terms.span().start,
                        format!(
                            "DoF `{}`: coefficient `{coef}` is used twice; each term has its own",
                            d.name.get_ref()
                        ),
                    ));
                }
                coefficients.push(coef.to_string());
                terms.push(Term {
                    coefficient: coefficients.len() - 1,
                    muscle: mi,
                    sign,
                });
            }
            dofs.push(Dof {
                name: d.name.get_ref().clone(),
                range: [lo * deg, hi * deg],
                terms,
            });
        }
        let coef = |s: &Spanned<String>| -> Result<usize, PrimaryError> {
            coefficients
                .iter()
                .position(|c| c == s.get_ref())
                .ok_or_else(|| {
                    at(
                        s.span().start,
                        format!(
                            "unknown coefficient `{}` (not in any DoF's terms)",
                            s.get_ref()
                        ),
                    )
                })
        };
        let margin = raw.margin_deg * deg;
        let mut constraints = Vec::new();
        for e in &raw.equal {
            let cs = e.coefficients.get_ref();
            if cs.len() < 2 {
                return Err(at(
                    e.coefficients.span().start,
                    "an [[equal]] needs at least two coefficients".into(),
                ));
            }
            let first = coef(&cs[0])?;
            for c in &cs[1..] {
                let ci = coef(c)?;
                constraints.push(Constraint {
                    kind: ConstraintKind::Equal,
                    label: format!("{} = {} ({})", cs[0].get_ref(), c.get_ref(), e.why),
                    terms: vec![(first, 1.0), (ci, -1.0)],
                    equality: true,
                    rhs: 0.0,
                });
            }
        }
        for g in &raw.greater {
            let ab = g.greater.get_ref();
            if ab.len() != 2 {
                return Err(at(
                    g.greater.span().start,
                    "`greater` takes two coefficients: [a, b] reads a > b".into(),
                ));
            }
            let (a, b) = (coef(&ab[0])?, coef(&ab[1])?);
            constraints.push(Constraint {
                kind: ConstraintKind::Greater,
                label: format!(
                    "{} > {} + margin ({})",
                    ab[0].get_ref(),
                    ab[1].get_ref(),
                    g.why
                ),
                terms: vec![(a, 1.0), (b, -1.0)],
                equality: false,
                rhs: margin,
            });
        }
        for l in &raw.at_least {
            let a = coef(&l.coefficient)?;
            let (value, shown) = match l.value.get_ref() {
                toml::Value::Float(v) => (*v * deg, format!("{v} deg")),
                toml::Value::Integer(v) => (*v as f64 * deg, format!("{v} deg")),
                toml::Value::String(s) => {
                    let dof_name = s.strip_prefix("half-range ").unwrap_or("");
                    let Some(d) = dofs.iter().find(|d| d.name == dof_name) else {
                        return Err(at(
                            l.value.span().start,
                            format!("`value` must be degrees or \"half-range <DoF>\" with a DoF of this file, found {s:?}"),
                        ));
                    };
                    (
                        0.5 * (d.range[1] - d.range[0]),
                        format!("half range of {dof_name}"),
                    )
                }
                other => {
                    return Err(at(
                        l.value.span().start,
                        format!("`value` must be degrees or \"half-range <DoF>\", found {other}"),
                    ))
                }
            };
            constraints.push(Constraint {
                kind: ConstraintKind::AtLeast,
                label: format!("{} >= {shown} ({})", l.coefficient.get_ref(), l.why),
                terms: vec![(a, 1.0)],
                equality: false,
                rhs: value,
            });
        }
        if raw.coverage {
            for d in &dofs {
                for (upper, kind) in [
                    (true, ConstraintKind::CoverUpper),
                    (false, ConstraintKind::CoverLower),
                ] {
                    let limit = if upper { d.range[1] } else { -d.range[0] };
                    if limit <= 0.0 {
                        continue;
                    }
                    let terms: Vec<(usize, f64)> = d
                        .terms
                        .iter()
                        .filter(|t| (t.sign > 0.0) == upper)
                        .map(|t| (t.coefficient, 1.0))
                        .collect();
                    let names: Vec<&str> = terms
                        .iter()
                        .map(|(c, _)| coefficients[*c].as_str())
                        .collect();
                    if terms.is_empty() {
                        return Err(PrimaryError {
                            file: file.into(),
                            line: None,
                            message: format!(
                                "DoF `{}` has no {} term, so it cannot reach its {} limit: give it one or move that limit to 0",
                                d.name,
                                if upper { "positive" } else { "negative" },
                                if upper { "upper" } else { "lower" }
                            ),
                        });
                    }
                    constraints.push(Constraint {
                        kind,
                        label: format!(
                            "{} >= {:.1} deg ({} muscles alone reach the {} limit of {})",
                            names.join(" + "),
                            limit / deg,
                            if upper { "flexing" } else { "extending" },
                            if upper { "upper" } else { "lower" },
                            d.name
                        ),
                        terms,
                        equality: false,
                        rhs: limit,
                    });
                }
            }
        }
        Ok(Self {
            file: file.into(),
            muscles,
            dofs,
            coefficients,
            min_coefficient: raw.min_coefficient_deg * deg,
            margin,
            constraints,
            objective: raw.objective,
        })
    }

    /// Solves the LP: minimise Σ coefficients subject to every constraint.
    pub fn solve(&self) -> Result<PrimarySolution, PrimaryError> {
        use microlp::{ComparisonOp, OptimizationDirection, Problem};
        let mut p = Problem::new(OptimizationDirection::Minimize);
        let weight = match self.objective {
            Objective::Balanced => 0.01,
            Objective::MinimumSum => 1.0,
        };
        let vars: Vec<_> = self
            .coefficients
            .iter()
            .map(|_| p.add_var(weight, (self.min_coefficient, f64::INFINITY)))
            .collect();
        if self.objective == Objective::Balanced {
            // t_g >= every coefficient of group g (one DoF's flexing or extending terms).
            for d in &self.dofs {
                for positive in [true, false] {
                    let group: Vec<usize> = d
                        .terms
                        .iter()
                        .filter(|t| (t.sign > 0.0) == positive)
                        .map(|t| t.coefficient)
                        .collect();
                    if group.len() < 2 {
                        continue;
                    }
                    let t = p.add_var(1.0, (0.0, f64::INFINITY));
                    for c in group {
                        p.add_constraint(
                            [(t, 1.0), (vars[c], -1.0)].as_slice(),
                            ComparisonOp::Ge,
                            0.0,
                        );
                    }
                }
            }
        }
        for c in &self.constraints {
            let expr: Vec<_> = c.terms.iter().map(|&(i, k)| (vars[i], k)).collect();
            let op = if c.equality {
                ComparisonOp::Eq
            } else {
                ComparisonOp::Ge
            };
            p.add_constraint(expr.as_slice(), op, c.rhs);
        }
        let fail = |message: String| PrimaryError {
            file: self.file.clone(),
            line: None,
            message,
        };
        let sol = match p.solve() {
            Ok(microlp::SolveOutcome::Solution(s)) => s,
            Ok(_) => return Err(fail("the LP solver stopped before it found a solution".into())),
            Err(microlp::Error::Infeasible) => {
                return Err(fail(
                    "the constraints cannot all hold together (infeasible): loosen an ordering, a lower bound or a range".into(),
                ))
            }
            Err(e) => return Err(fail(format!("the LP solver failed: {e}"))),
        };
        let coefficients: Vec<f64> = vars.iter().map(|&v| sol[v]).collect();
        Ok(PrimarySolution::new(self, coefficients))
    }
}

/// Solved coefficients, the matrix they make, and each constraint's slack.
#[derive(Debug, Clone, PartialEq)]
pub struct PrimarySolution {
    /// One value per coefficient name, radians per unit activation (all ≥ 0; the sign is in
    /// the term).
    pub coefficients: Vec<f64>,
    /// `M`, row-major: `dofs × muscles`.
    pub matrix: Vec<Vec<f64>>,
    /// `lhs − rhs` of each constraint (0 for a binding one).
    pub slacks: Vec<f64>,
}

/// Slack below which a constraint counts as binding, radians.
pub const BINDING_TOL: f64 = 1e-9;

impl PrimarySolution {
    /// The matrix and slacks of given coefficient values (solved, or from elsewhere to check).
    pub fn new(c: &PrimaryConstraints, coefficients: Vec<f64>) -> Self {
        let mut matrix = vec![vec![0.0; c.muscles.len()]; c.dofs.len()];
        for (r, d) in c.dofs.iter().enumerate() {
            for t in &d.terms {
                matrix[r][t.muscle] += t.sign * coefficients[t.coefficient];
            }
        }
        let slacks = c
            .constraints
            .iter()
            .map(|k| {
                k.terms
                    .iter()
                    .map(|&(i, w)| w * coefficients[i])
                    .sum::<f64>()
                    - k.rhs
            })
            .collect();
        Self {
            coefficients,
            matrix,
            slacks,
        }
    }

    /// The constraints that bind (equalities always do; they are left out), in file order.
    pub fn binding<'a>(&self, c: &'a PrimaryConstraints) -> Vec<&'a Constraint> {
        c.constraints
            .iter()
            .zip(&self.slacks)
            .filter(|(k, s)| !k.equality && s.abs() <= BINDING_TOL)
            .map(|(k, _)| k)
            .collect()
    }

    /// The coefficients held at `min_coefficient_deg`.
    pub fn at_minimum<'a>(&self, c: &'a PrimaryConstraints) -> Vec<&'a str> {
        c.coefficients
            .iter()
            .zip(&self.coefficients)
            .filter(|(_, v)| (**v - c.min_coefficient).abs() <= BINDING_TOL)
            .map(|(n, _)| n.as_str())
            .collect()
    }

    /// Every constraint that does not hold to within `tol`, as its label and slack.
    pub fn violations(&self, c: &PrimaryConstraints, tol: f64) -> Vec<(String, f64)> {
        let mut out: Vec<(String, f64)> = c
            .constraints
            .iter()
            .zip(&self.slacks)
            .filter(|(k, s)| {
                if k.equality {
                    s.abs() > tol
                } else {
                    **s < -tol
                }
            })
            .map(|(k, s)| (k.label.clone(), *s))
            .collect();
        for (n, v) in c.coefficients.iter().zip(&self.coefficients) {
            if *v < c.min_coefficient - tol {
                out.push((format!("{n} >= min_coefficient"), v - c.min_coefficient));
            }
        }
        out
    }

    /// `q = M a`, clamped to the DoF ranges. `a` has one activation per muscle (clamped to
    /// [0, 1]; NaN counts as 0), `q` one value per DoF.
    pub fn posture(&self, c: &PrimaryConstraints, a: &[f64], q: &mut [f64]) {
        for (r, row) in self.matrix.iter().enumerate() {
            let mut v = 0.0;
            for (m, w) in row.iter().enumerate() {
                let x = a.get(m).copied().unwrap_or(0.0);
                let x = if x.is_nan() { 0.0 } else { x.clamp(0.0, 1.0) };
                v += w * x;
            }
            if let Some(out) = q.get_mut(r) {
                *out = v.clamp(c.dofs[r].range[0], c.dofs[r].range[1]);
            }
        }
    }

    /// One DoF's equation with its solved coefficients, in degrees: `TCMC = -6.0 epb -5.0 apb ...`.
    pub fn equation(&self, c: &PrimaryConstraints, dof: usize) -> String {
        let d = &c.dofs[dof];
        let mut s = format!("{} =", d.name);
        for t in &d.terms {
            let v = self.coefficients[t.coefficient].to_degrees();
            s += &format!(
                " {}{:.2} {}",
                if t.sign > 0.0 { "+" } else { "-" },
                v,
                c.muscles[t.muscle]
            );
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_one_has_22_dofs_29_muscles_and_its_sparsity() {
        let c = PrimaryConstraints::shipped().unwrap();
        assert_eq!(c.dofs.len(), 22);
        assert_eq!(c.muscles.len(), 29);
        // IMCP = -A6 ed -B6 ei +C6 ip2 +D6 id1 +E6 l1 +F6 fds +G6 fdp: 7 muscles.
        let imcp = c.dofs.iter().find(|d| d.name == "IMCP").unwrap();
        assert_eq!(imcp.terms.len(), 7);
        assert_eq!(
            c.coefficients.len(),
            c.dofs.iter().map(|d| d.terms.len()).sum::<usize>()
        );
    }

    #[test]
    fn bad_files_name_the_line() {
        let text = SHIPPED.replace("terms = \"-A9 id1 +B9 ip2\"", "terms = \"-A9 idx +B9 ip2\"");
        let e = PrimaryConstraints::parse(&text, Path::new("p.toml")).unwrap_err();
        assert!(e.message.contains("unknown muscle `idx`"), "{e}");
        let line = text.lines().position(|l| l.contains("idx")).unwrap() + 1;
        assert_eq!(e.line, Some(line));
        let text = SHIPPED.replace("greater = [\"A1\", \"B1\"]", "greater = [\"A1\", \"Z1\"]");
        let e = PrimaryConstraints::parse(&text, Path::new("p.toml")).unwrap_err();
        assert!(e.to_string().contains("unknown coefficient `Z1`"), "{e}");
    }

    #[test]
    fn the_solved_coefficients_satisfy_every_constraint() {
        let c = PrimaryConstraints::shipped().unwrap();
        let s = c.solve().unwrap();
        assert_eq!(s.violations(&c, 1e-9), Vec::<(String, f64)>::new());
        // Recompute each kind by hand from the matrix, independently of the slacks.
        let deg = std::f64::consts::PI / 180.0;
        let get = |n: &str| s.coefficients[c.coefficients.iter().position(|x| x == n).unwrap()];
        // Eq. 1 and 2
        for g in [["A6", "A10", "A14", "A19"], ["A7", "A11", "A15", "A20"]] {
            for n in &g[1..] {
                assert!((get(g[0]) - get(n)).abs() < 1e-12);
            }
        }
        // Eq. 3 with the margin, and the paper's fds example (PIP above MCP)
        assert!(get("A1") >= get("B1") + deg - 1e-12);
        assert!(get("F7") > get("F6"));
        // Eq. 4
        assert!(get("C1") >= 12.0 * deg - 1e-12);
        // Range coverage, from the matrix: all flexors of a DoF at 1 reach its upper limit,
        // all extensors its lower limit.
        for (r, d) in c.dofs.iter().enumerate() {
            let row = &s.matrix[r];
            let up: f64 = row.iter().filter(|w| **w > 0.0).sum();
            let down: f64 = row.iter().filter(|w| **w < 0.0).sum();
            assert!(up >= d.range[1] - 1e-9, "{}: flexors reach {up}", d.name);
            assert!(
                down <= d.range[0] + 1e-9,
                "{}: extensors reach {down}",
                d.name
            );
        }
        // the sign pattern is Table I's
        let imcp = c.dofs.iter().position(|d| d.name == "IMCP").unwrap();
        let ed = c.muscles.iter().position(|m| m == "ed").unwrap();
        let fds = c.muscles.iter().position(|m| m == "fds").unwrap();
        let op = c.muscles.iter().position(|m| m == "op").unwrap();
        assert!(s.matrix[imcp][ed] < 0.0 && s.matrix[imcp][fds] > 0.0);
        assert_eq!(s.matrix[imcp][op], 0.0);
        assert!(!s.binding(&c).is_empty());
    }

    #[test]
    fn editing_a_constraint_changes_the_solution() {
        let c0 = PrimaryConstraints::shipped().unwrap();
        let s0 = c0.solve().unwrap();
        // Let op cover the whole TCMC range instead of half of it.
        let text = SHIPPED.replace("value = \"half-range TCMC\"", "value = 24.0");
        assert_ne!(text, SHIPPED);
        let c1 = PrimaryConstraints::parse(&text, Path::new("edited.toml")).unwrap();
        let s1 = c1.solve().unwrap();
        let i = c0.coefficients.iter().position(|x| x == "C1").unwrap();
        assert!(
            (s0.coefficients[i].to_degrees() - 12.0).abs() < 1e-6,
            "{}",
            s0.coefficients[i].to_degrees()
        );
        assert!((s1.coefficients[i].to_degrees() - 24.0).abs() < 1e-6);
        assert!(s1.violations(&c1, 1e-9).is_empty());
        // and a wider DoF range moves the coverage constraint
        let text = SHIPPED.replace(
            "name = \"IDIP\"\nrange_deg = [0.0, 90.0]",
            "name = \"IDIP\"\nrange_deg = [0.0, 100.0]",
        );
        let c2 = PrimaryConstraints::parse(&text, Path::new("edited.toml")).unwrap();
        let s2 = c2.solve().unwrap();
        let f8 = c0.coefficients.iter().position(|x| x == "F8").unwrap();
        assert!(s2.coefficients[f8] > s0.coefficients[f8] + 1e-3);
    }

    #[test]
    fn contradictory_constraints_are_infeasible() {
        let text = format!(
            "{SHIPPED}\n[[greater]]\nwhy = \"contradiction\"\ngreater = [\"B1\", \"A1\"]\n"
        );
        let c = PrimaryConstraints::parse(&text, Path::new("p.toml")).unwrap();
        let e = c.solve().unwrap_err();
        assert!(e.message.contains("infeasible"), "{e}");
    }
}
