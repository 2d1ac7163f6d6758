//! The grasp database: the 33 grasps of the Feix taxonomy, each with its five parameters, and
//! grasp requests (a grasp id or raw parameters, plus an optional contact scheme).
//!
//! The taxonomy's attributes (`data/feix_grasp_taxonomy.csv`: type, opposition, thumb position,
//! virtual finger 2) set the parameters by one rule each, so every grasp's choice can be read off
//! its row:
//!
//! | parameter | rule |
//! |---|---|
//! | power/precision | power 0, intermediate 0.5, precision 1 |
//! | number of fingers | the fingers in VF2: one 0, two 0.25, three 0.5, four 1 |
//! | thumb opposition | thumb abducted 1, adducted 0 |
//! | closure | 1: the target is always the closed hand; contact stops each finger (§IV-A) |
//! | finger adduction | palm and side oppositions 1 (fingers together), pad 0.2 (spread a little, as the paper's tripod and palmar pinch) |
//!
//! The digits expected in contact are VF2's fingers and the thumb, except in the Fixed Hook,
//! the one grasp of the table where the thumb takes no part (its VF1 is the palm alone).

use crate::secondary::{check_parameters, ParameterError};

/// The taxonomy table, copied from `shared/data/grasp_taxonomy` (provenance in data/README.md).
pub const TAXONOMY_CSV: &str = include_str!("../data/feix_grasp_taxonomy.csv");

/// A digit of the hand, as the taxonomy numbers them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Digit {
    Thumb = 1,
    Index = 2,
    Middle = 3,
    Ring = 4,
    Little = 5,
}

impl Digit {
    pub fn from_number(n: u8) -> Option<Self> {
        Some(match n {
            1 => Digit::Thumb,
            2 => Digit::Index,
            3 => Digit::Middle,
            4 => Digit::Ring,
            5 => Digit::Little,
            _ => return None,
        })
    }
    pub fn from_name(s: &str) -> Option<Self> {
        Some(match s {
            "thumb" => Digit::Thumb,
            "index" => Digit::Index,
            "middle" => Digit::Middle,
            "ring" => Digit::Ring,
            "little" => Digit::Little,
            _ => return None,
        })
    }
}

/// One grasp of the taxonomy with its parameters.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Grasp {
    pub id: u32,
    pub name: String,
    /// power | intermediate | precision
    pub kind: String,
    /// palm | pad | side
    pub opposition: String,
    /// abducted | adducted
    pub thumb: String,
    /// The digits of virtual finger 2, as in the table (`2-5`).
    pub vf2: String,
    /// power, fingers, opposition, closure, adduction.
    pub parameters: [f64; 5],
    /// The digits expected in contact: the thumb (except in the Fixed Hook) and VF2.
    pub contact: Vec<Digit>,
}

fn digits(vf2: &str) -> Option<Vec<Digit>> {
    let (a, b) = match vf2.split_once('-') {
        Some((a, b)) => (a.parse::<u8>().ok()?, b.parse::<u8>().ok()?),
        None => {
            let a = vf2.parse::<u8>().ok()?;
            (a, a)
        }
    };
    (a..=b).map(Digit::from_number).collect()
}

/// The fingers parameter of a count of non-thumb fingers.
pub fn fingers_parameter(count: usize) -> f64 {
    match count {
        0 | 1 => 0.0,
        2 => 0.25,
        3 => 0.5,
        _ => 1.0,
    }
}

/// The 33 grasps, in taxonomy order. Errors name the table's line.
pub fn grasps() -> Result<Vec<Grasp>, String> {
    let mut out = Vec::new();
    for (i, line) in TAXONOMY_CSV.lines().enumerate().skip(1) {
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        let bad = |m: &str| {
            format!(
                "synergy-plugins/muscle/data/feix_grasp_taxonomy.csv:{}: {m}",
                i + 1
            )
        };
        if f.len() != 7 {
            return Err(bad(
                "expected 7 columns: id,name,type,opposition,thumb,vf2,cell",
            ));
        }
        let id: u32 = f[0].parse().map_err(|_| bad("id is not a number"))?;
        let power = match f[2] {
            "power" => 0.0,
            "intermediate" => 0.5,
            "precision" => 1.0,
            _ => return Err(bad("type must be power, intermediate or precision")),
        };
        let vf2 =
            digits(f[5]).ok_or_else(|| bad("vf2 must be digits 1-5 or a range such as 2-5"))?;
        let opposition = match f[4] {
            "abducted" => 1.0,
            "adducted" => 0.0,
            _ => return Err(bad("thumb must be abducted or adducted")),
        };
        let adduction = match f[3] {
            "palm" | "side" => 1.0,
            "pad" => 0.2,
            _ => return Err(bad("opposition must be palm, pad or side")),
        };
        let fingers = vf2.iter().filter(|d| **d != Digit::Thumb).count();
        let mut contact = if f[1] == "Fixed Hook" {
            vec![]
        } else {
            vec![Digit::Thumb]
        };
        contact.extend(vf2.iter().copied().filter(|d| *d != Digit::Thumb));
        out.push(Grasp {
            id,
            name: f[1].to_string(),
            kind: f[2].to_string(),
            opposition: f[3].to_string(),
            thumb: f[4].to_string(),
            vf2: f[5].to_string(),
            parameters: [
                power,
                fingers_parameter(fingers),
                opposition,
                1.0,
                adduction,
            ],
            contact,
        });
    }
    Ok(out)
}

/// What a request asks for.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    /// A taxonomy grasp by id (`14`) or name (`tripod`, any case).
    Grasp(String),
    Parameters([f64; 5]),
}

/// A grasp request: a target and, optionally, which digits must touch.
#[derive(Debug, Clone, PartialEq)]
pub struct Request {
    pub target: Target,
    pub contact: Option<Vec<Digit>>,
}

/// A request resolved to parameters and the expected contacts.
#[derive(Debug, Clone, PartialEq)]
pub struct Resolved {
    pub name: String,
    pub parameters: [f64; 5],
    pub contact: Vec<Digit>,
    /// Whether `contact` is the request's own contact scheme (which then also says which
    /// fingers take part, [`SecondLevel::activations_for`](crate::SecondLevel::activations_for)),
    /// rather than the grasp's default.
    pub scheme: bool,
}

/// Why a request cannot be served.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RequestError {
    #[error("unknown grasp `{0}`: give a taxonomy id 1-33 or a name such as `tripod` or `large diameter` (see `synhand muscle grasps`)")]
    UnknownGrasp(String),
    #[error(transparent)]
    Parameters(#[from] ParameterError),
    #[error("a contact scheme needs at least one digit")]
    EmptyContact,
    #[error("{0}")]
    Table(String),
}

impl Request {
    /// The parameters and contacts. A contact scheme overrides the number-of-fingers parameter
    /// with the count of its non-thumb digits, as the paper does.
    pub fn resolve(&self) -> Result<Resolved, RequestError> {
        let (name, mut parameters, mut contact) = match &self.target {
            Target::Parameters(p) => {
                check_parameters(p)?;
                ("parameters".to_string(), *p, vec![])
            }
            Target::Grasp(g) => {
                let all = grasps().map_err(RequestError::Table)?;
                let key = g.trim().to_lowercase();
                let found = all
                    .into_iter()
                    .find(|x| x.id.to_string() == key || x.name.to_lowercase() == key)
                    .ok_or_else(|| RequestError::UnknownGrasp(g.clone()))?;
                (found.name, found.parameters, found.contact)
            }
        };
        let scheme = self.contact.is_some();
        if let Some(c) = &self.contact {
            if c.is_empty() {
                return Err(RequestError::EmptyContact);
            }
            let mut c = c.clone();
            c.sort();
            c.dedup();
            parameters[1] = fingers_parameter(c.iter().filter(|d| **d != Digit::Thumb).count());
            contact = c;
        }
        Ok(Resolved {
            name,
            parameters,
            contact,
            scheme,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thirty_three_grasps_with_parameters_in_range() {
        let g = grasps().unwrap();
        assert_eq!(g.len(), 33);
        for x in &g {
            check_parameters(&x.parameters).unwrap();
        }
        let tripod = g.iter().find(|x| x.name == "Tripod").unwrap();
        // precision, two fingers (2-3), thumb abducted, closed, pad
        assert_eq!(tripod.parameters, [1.0, 0.25, 1.0, 1.0, 0.2]);
        assert_eq!(
            tripod.contact,
            vec![Digit::Thumb, Digit::Index, Digit::Middle]
        );
        let large = g.iter().find(|x| x.id == 1).unwrap();
        assert_eq!(large.parameters, [0.0, 1.0, 1.0, 1.0, 1.0]);
    }

    #[test]
    fn requests_by_id_name_and_parameters_with_a_contact_scheme() {
        let r = Request {
            target: Target::Grasp("tripod".into()),
            contact: None,
        }
        .resolve()
        .unwrap();
        assert_eq!(r.name, "Tripod");
        let by_id = Request {
            target: Target::Grasp("14".into()),
            contact: None,
        }
        .resolve()
        .unwrap();
        assert_eq!(r, by_id);
        // The paper's Fig. 3(d): tripod with the index excluded -> thumb and middle only.
        let r = Request {
            target: Target::Grasp("Tripod".into()),
            contact: Some(vec![Digit::Middle, Digit::Thumb]),
        }
        .resolve()
        .unwrap();
        assert_eq!(r.contact, vec![Digit::Thumb, Digit::Middle]);
        assert_eq!(r.parameters[1], 0.0, "one finger opposes the thumb");
        let e = Request {
            target: Target::Grasp("tripple".into()),
            contact: None,
        }
        .resolve()
        .unwrap_err();
        assert!(e.to_string().contains("unknown grasp `tripple`"), "{e}");
        let e = Request {
            target: Target::Parameters([0.0, 0.0, 2.0, 0.0, 0.0]),
            contact: None,
        }
        .resolve()
        .unwrap_err();
        assert!(e.to_string().contains("`opposition` = 2"), "{e}");
    }
}
