//! The `muscle` synergy source: five grasp parameters → activations (second level) → the 22
//! DoFs (first level) → the shipped Shadow hand's actuators.
//!
//! ## The Shadow remap
//!
//! | Shadow | model DoF |
//! |---|---|
//! | THJ5, THJ4, THJ3, THJ2, THJ1 | TRot, −TAbd (the model's abduction is negative), TCMC, TMCP, TPIP |
//! | FFJ4, FFJ3 (MF, RF alike) | IAbd, IMCP |
//! | FFJ2, FFJ1 | the coupled J0 = IPIP + IDIP, split equally (J2 = J1 = J0 / 2) |
//! | LFJ5, LFJ4, LFJ3 | LCMC, LAbd, LMCP |
//! | LFJ2, LFJ1 | J0 = LPIP + LDIP, split equally |
//! | WRJ2, WRJ1 | 0 (the wrist is not part of the model) |
//!
//! The real Shadow hand drives J1 and J2 of each finger through one tendon (J0 = J1 + J2), which
//! is how the paper sent the 22 DoFs to its 18 actuators; the shipped URDF keeps J1 and J2 as
//! separate joints, so J0 is split equally between them. The abduction signs are not calibrated
//! against the real hand. Every value is clamped to the URDF's limits.
//!
//! `z` is the five parameters themselves; `S = ∂q/∂z` is taken by central differences (the map
//! is piecewise linear: clamps make it kink).

use crate::primary::{PrimaryConstraints, PrimarySolution};
use crate::secondary::{SecondLevel, PARAMETERS};
use faer::MatMut;
use synhand_core::error::SynergyError;
use synhand_core::{HandKinematics, InputKind, SynergySource};

/// Largest actuator count the source writes without allocating.
const MAX_ACTUATORS: usize = 64;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Take {
    Dof {
        dof: usize,
        sign: f64,
    },
    /// Half of `pip + dip` (one of the two coupled joints).
    Coupled {
        pip: usize,
        dip: usize,
    },
    Zero,
}

/// The muscle model as a synergy source on the Shadow hand.
pub struct MuscleSource {
    names: Vec<String>,
    primary: PrimaryConstraints,
    matrix: PrimarySolution,
    second: SecondLevel,
    takes: Vec<Take>,
    limits: Vec<[f64; 2]>,
}

impl MuscleSource {
    /// The source for `hand` (which must have the Shadow hand's actuator names).
    pub fn new(
        primary: PrimaryConstraints,
        second: SecondLevel,
        hand: &dyn HandKinematics,
    ) -> Result<Self, String> {
        if primary.dofs.len() != 22 || primary.muscles.len() != 29 {
            return Err(format!(
                "the Shadow remap expects 22 DoFs and 29 muscles; the constraint file has {} and {}",
                primary.dofs.len(),
                primary.muscles.len()
            ));
        }
        let matrix = primary.solve().map_err(|e| e.to_string())?;
        let dof = |n: &str| -> Result<usize, String> {
            primary
                .dofs
                .iter()
                .position(|d| d.name == n)
                .ok_or_else(|| {
                    format!("the constraint file has no DoF `{n}`, which the Shadow remap needs")
                })
        };
        let mut takes = Vec::new();
        let mut missing = Vec::new();
        let acts = hand.actuators();
        if acts.len() > MAX_ACTUATORS {
            return Err(format!(
                "hand `{}` has more than {MAX_ACTUATORS} actuators",
                hand.name()
            ));
        }
        for a in acts {
            let n = a.name.as_str();
            let t = match n {
                "THJ5" => Take::Dof {
                    dof: dof("TRot")?,
                    sign: 1.0,
                },
                "THJ4" => Take::Dof {
                    dof: dof("TAbd")?,
                    sign: -1.0,
                },
                "THJ3" => Take::Dof {
                    dof: dof("TCMC")?,
                    sign: 1.0,
                },
                "THJ2" => Take::Dof {
                    dof: dof("TMCP")?,
                    sign: 1.0,
                },
                "THJ1" => Take::Dof {
                    dof: dof("TPIP")?,
                    sign: 1.0,
                },
                "WRJ1" | "WRJ2" => Take::Zero,
                _ => {
                    let (finger, j) = n.split_at(n.len().saturating_sub(1));
                    let f = match finger {
                        "FFJ" => "I",
                        "MFJ" => "M",
                        "RFJ" => "R",
                        "LFJ" => "L",
                        _ => {
                            missing.push(n.to_string());
                            continue;
                        }
                    };
                    match (f, j) {
                        (_, "4") => Take::Dof {
                            dof: dof(&format!("{f}Abd"))?,
                            sign: 1.0,
                        },
                        (_, "3") => Take::Dof {
                            dof: dof(&format!("{f}MCP"))?,
                            sign: 1.0,
                        },
                        (_, "2") | (_, "1") => Take::Coupled {
                            pip: dof(&format!("{f}PIP"))?,
                            dip: dof(&format!("{f}DIP"))?,
                        },
                        ("L", "5") => Take::Dof {
                            dof: dof("LCMC")?,
                            sign: 1.0,
                        },
                        _ => {
                            missing.push(n.to_string());
                            continue;
                        }
                    }
                }
            };
            takes.push(t);
        }
        if !missing.is_empty() || takes.len() != acts.len() {
            return Err(format!(
                "the muscle model drives the Shadow hand (`hand = \"shadow\"`); hand `{}` has actuators it cannot map: {missing:?}",
                hand.name()
            ));
        }
        Ok(Self {
            names: PARAMETERS.iter().map(|(n, _)| n.to_string()).collect(),
            limits: acts.iter().map(|a| a.limits).collect(),
            primary,
            matrix,
            second,
            takes,
        })
    }

    /// The solved first level (for reports).
    pub fn primary(&self) -> (&PrimaryConstraints, &PrimarySolution) {
        (&self.primary, &self.matrix)
    }

    fn remap(&self, q22: &[f64], q: &mut [f64]) {
        for (i, (t, out)) in self.takes.iter().zip(q.iter_mut()).enumerate() {
            let v = match *t {
                Take::Dof { dof, sign } => sign * q22[dof],
                Take::Coupled { pip, dip } => 0.5 * (q22[pip] + q22[dip]),
                Take::Zero => 0.0,
            };
            let [lo, hi] = self.limits[i];
            *out = v.clamp(lo, hi);
        }
    }

    /// Parameters → Shadow posture (stack buffers only: no allocation).
    fn posture_into(&self, p: &[f64], q: &mut [f64]) -> Result<(), SynergyError> {
        self.posture_for(p, None, q)
    }

    /// Parameters and the digits of a contact scheme (`None`: none) → Shadow posture, clamped to
    /// the hand's limits (see [`SecondLevel::activations_for`]). `q` has the hand's actuator
    /// count. Allocates nothing.
    pub fn posture_for(
        &self,
        p: &[f64],
        digits: Option<&[crate::taxonomy::Digit]>,
        q: &mut [f64],
    ) -> Result<(), SynergyError> {
        if q.len() != self.takes.len() {
            return Err(SynergyError::Dimension {
                source_name: "muscle".into(),
                what: "posture",
                got: q.len(),
                expected: self.takes.len(),
            });
        }
        let (mut a, mut q22) = ([0.0; 29], [0.0; 22]);
        self.second
            .activations_for(p, digits, &mut a)
            .map_err(|e| SynergyError::Fit {
                source_name: "muscle".into(),
                message: e.to_string(),
            })?;
        self.matrix.posture(&self.primary, &a, &mut q22);
        self.remap(&q22, q);
        Ok(())
    }
}

impl SynergySource for MuscleSource {
    fn method(&self) -> &str {
        "muscle"
    }
    fn input_kind(&self) -> InputKind {
        InputKind::GraspParameters
    }
    fn input_names(&self) -> &[String] {
        &self.names
    }
    fn input_range(&self, _index: usize) -> (f64, f64) {
        (0.0, 1.0)
    }
    fn synergy_dim(&self) -> usize {
        5
    }
    fn posture_dim(&self) -> usize {
        self.takes.len()
    }

    fn decode(
        &mut self,
        input: &[f64],
        z: &mut [f64],
        posture: &mut [f64],
    ) -> Result<(), SynergyError> {
        synhand_core::synergy::check_decode(self, input, z, posture)?;
        self.posture_into(input, posture)?;
        z.copy_from_slice(input);
        Ok(())
    }

    fn synergy_matrix(&self, z: &[f64], mut s: MatMut<'_, f64>) -> Result<(), SynergyError> {
        let n = self.takes.len();
        let (mut qp, mut qm) = ([0.0; MAX_ACTUATORS], [0.0; MAX_ACTUATORS]);
        let mut p = [0.0; 5];
        let h = 1e-4;
        for k in 0..5 {
            p.copy_from_slice(&z[..5]);
            let (lo, hi) = ((z[k] - h).max(0.0), (z[k] + h).min(1.0));
            p[k] = hi;
            self.posture_into(&p, &mut qp[..n])?;
            p[k] = lo;
            self.posture_into(&p, &mut qm[..n])?;
            for r in 0..n {
                s[(r, k)] = (qp[r] - qm[r]) / (hi - lo);
            }
        }
        Ok(())
    }
}
