//! Contacts between a hand and an object: where they are, their normals, the link and finger
//! each lies on, and how each transmits force.
//!
//! A contact point `c` lies on the object's surface, in the hand's base frame (metres). Its
//! normal `n` is the unit vector **into the object** at `c`: the direction in which the finger
//! pushes, so a contact's normal force `λ·n` is positive while it presses. The contact is fixed
//! to a link of the hand, which is what its Jacobian follows.
//!
//! Contacts come from a contact-stopped closing ([`contacts_from_closing`]: the pieces of each
//! finger that touched, at their closest points to the object's surface), or are given by the
//! user as link, point and normal in the link's frame ([`ContactFile`]), so a grasp can be
//! analysed without an object model.

use crate::GraspError;
use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};
use synhand_core::contact::Object;
use synhand_core::grasp::ContactModel;
use synhand_core::HandKinematics;

/// One contact.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Contact {
    /// The link the contact is fixed to.
    pub link: String,
    /// The finger (reference point) it belongs to, where known.
    pub finger: Option<String>,
    /// The contact point in the hand's base frame, metres.
    #[serde(serialize_with = "ser_point")]
    pub point: Point3<f64>,
    /// The unit normal into the object, base frame.
    #[serde(serialize_with = "ser_vector")]
    pub normal: Vector3<f64>,
    pub model: ContactModel,
    /// How far the finger's surface still is from the object's along the normal, metres (0 for
    /// given contacts; a closing stops each finger at its last sample before contact, so it
    /// leaves up to one sample's motion). The quasi-static model counts it as a compression the
    /// squeeze must first make up.
    pub gap: f64,
}

fn ser_point<S: serde::Serializer>(p: &Point3<f64>, s: S) -> Result<S::Ok, S::Error> {
    [p.x, p.y, p.z].serialize(s)
}

fn ser_vector<S: serde::Serializer>(v: &Vector3<f64>, s: S) -> Result<S::Ok, S::Error> {
    [v.x, v.y, v.z].serialize(s)
}

impl Contact {
    /// Two unit tangents `(t1, t2)` with `t1 × t2 = n`.
    pub fn tangents(&self) -> (Vector3<f64>, Vector3<f64>) {
        tangents(&self.normal)
    }
}

/// Two unit vectors completing `n` (unit) to a right-handed frame `(t1, t2, n)`.
pub fn tangents(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let a = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let t1 = (a - n * a.dot(n)).normalize();
    let t2 = n.cross(&t1);
    (t1, t2)
}

/// Checks one contact's numbers: a finite point and a unit normal (a zero or NaN normal is an
/// error naming `what`).
pub(crate) fn check_contact(
    what: &str,
    point: &[f64; 3],
    normal: &[f64; 3],
) -> Result<Vector3<f64>, GraspError> {
    if point.iter().any(|v| !v.is_finite()) {
        return Err(GraspError::input(
            format!("{what}.point"),
            format!("expected three finite numbers (metres), found {point:?}"),
        ));
    }
    let n = Vector3::from(*normal);
    let len = n.norm();
    if !(len.is_finite() && len > 1e-9) {
        return Err(GraspError::input(
            format!("{what}.normal"),
            format!("expected a non-zero finite direction, found {normal:?}"),
        ));
    }
    Ok(n / len)
}

/// The contacts of fingers that touched `object`: for each finger `f` and each piece `k` in
/// `pieces[f]` (as [`Closing::contact_pieces`](synhand_core::contact::Closing::contact_pieces)
/// reports them), the point of the piece's axis nearest the object (the signed distance along a
/// segment is convex for a convex object, so a golden-section search finds it), its nearest
/// surface point and the normal there. Fingers are capsules of the hand's collision radii
/// (`default_radius` where it has none), as in the closing.
pub fn contacts_from_closing(
    hand: &dyn HandKinematics,
    q: &[f64],
    object: &Object,
    pieces: &[Vec<usize>],
    default_radius: f64,
    model: ContactModel,
) -> Result<Vec<Contact>, GraspError> {
    let chains = hand.finger_chains(q)?;
    let names = hand.reference_points();
    let mut out = Vec::new();
    for (f, chain) in chains.iter().enumerate() {
        let Some(ps) = pieces.get(f) else { continue };
        let radii = chain.capsule_radii(default_radius);
        for &k in ps {
            if k + 1 >= chain.points.len() {
                return Err(GraspError::input(
                    "contact_pieces",
                    format!(
                        "finger {f} has {} pieces, but piece {k} is named",
                        chain.points.len() - 1
                    ),
                ));
            }
            let link = chain.links.get(k).cloned().ok_or_else(|| {
                GraspError::input(
                    "contact_pieces",
                    format!("hand `{}` names no link for its finger pieces", hand.name()),
                )
            })?;
            let (a, b) = (chain.points[k], chain.points[k + 1]);
            let s = nearest_on_segment(object, &a, &b);
            let p = a + (b - a) * s;
            let Some((c, outward)) = object.surface_point(&p) else {
                return Err(GraspError::input(
                    "contact_pieces",
                    format!("finger {f}, piece {k}: its axis passes through the object's centre line, so no contact normal is defined"),
                ));
            };
            let gap = (object.signed_distance(&p) - radii[k]).max(0.0);
            out.push(Contact {
                link,
                finger: names.get(chain.reference_point).map(|r| r.name.clone()),
                point: c,
                normal: -outward,
                model,
                gap,
            });
        }
    }
    if out.is_empty() {
        return Err(GraspError::input(
            "contacts",
            "no finger touches the object: there is no grasp to analyse",
        ));
    }
    Ok(out)
}

/// Every piece of every finger whose capsule lies within `tolerance` of the object's surface, as
/// `contact_pieces` for [`contacts_from_closing`].
pub fn pieces_near(
    hand: &dyn HandKinematics,
    q: &[f64],
    object: &Object,
    default_radius: f64,
    tolerance: f64,
) -> Result<Vec<Vec<usize>>, GraspError> {
    let chains = hand.finger_chains(q)?;
    Ok(chains
        .iter()
        .map(|c| {
            let r = c.capsule_radii(default_radius);
            c.points
                .windows(2)
                .zip(&r)
                .enumerate()
                .filter(|(_, (w, r))| object.segment_distance(&w[0], &w[1]) - **r <= tolerance)
                .map(|(k, _)| k)
                .collect()
        })
        .collect())
}

/// The contacts of `hand` at `q` with `object` as they are: every finger piece within
/// `tolerance` of the surface ([`pieces_near`]) and its contact ([`contacts_from_closing`]).
/// Empty when nothing touches. For pictures and viewers; an analysis names its pieces.
pub fn touching(
    hand: &dyn HandKinematics,
    q: &[f64],
    object: &Object,
    default_radius: f64,
    tolerance: f64,
) -> Result<Vec<Contact>, GraspError> {
    let pieces = pieces_near(hand, q, object, default_radius, tolerance)?;
    if pieces.iter().all(|p| p.is_empty()) {
        return Ok(Vec::new());
    }
    contacts_from_closing(
        hand,
        q,
        object,
        &pieces,
        default_radius,
        ContactModel::HardFinger,
    )
}

/// The parameter `s ∈ [0, 1]` of the point of segment `a`–`b` nearest the object (golden-section
/// search on the convex signed distance).
fn nearest_on_segment(object: &Object, a: &Point3<f64>, b: &Point3<f64>) -> f64 {
    let f = |s: f64| object.signed_distance(&(a + (b - a) * s));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    let mut x1 = hi - g * (hi - lo);
    let mut x2 = lo + g * (hi - lo);
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..60 {
        if f1 <= f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - g * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + g * (hi - lo);
            f2 = f(x2);
        }
    }
    let s = 0.5 * (lo + hi);
    // The ends, where the minimum may sit exactly.
    [(0.0, f(0.0)), (1.0, f(1.0)), (s, f(s))]
        .into_iter()
        .min_by(|x, y| x.1.total_cmp(&y.1))
        .unwrap()
        .0
}

/// Contacts given by hand, in TOML or JSON:
///
/// ```toml
/// object_centre = [0.0, 0.0, 0.1]     # optional, base frame; default: the contacts' centroid
/// [[contact]]
/// link = "rh_ffdistal"
/// point = [0.0, -0.008, 0.02]         # in the link's frame, metres
/// normal = [0.0, -1.0, 0.0]           # in the link's frame, into the object
/// model = "soft-finger"               # optional; default: [grasp] contact_model
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactFile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub object_centre: Option<[f64; 3]>,
    #[serde(default)]
    pub contact: Vec<ContactSpec>,
}

/// One contact of a [`ContactFile`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactSpec {
    pub link: String,
    pub point: [f64; 3],
    pub normal: [f64; 3],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ContactModel>,
}

impl ContactFile {
    /// Reads a contact file (`.json` as JSON, anything else as TOML); errors name the file and
    /// the line.
    pub fn load(path: &std::path::Path) -> Result<Self, GraspError> {
        let text = synhand_core::output::read_input(path).map_err(|e| {
            GraspError::input("contacts", format!("cannot read {}: {e}", path.display()))
        })?;
        let at = |line: Option<usize>, m: String| {
            GraspError::input(
                "contacts",
                format!(
                    "{}{}: {m}",
                    path.display(),
                    line.map(|l| format!(":{l}")).unwrap_or_default()
                ),
            )
        };
        if path.extension().is_some_and(|e| e == "json") {
            serde_json::from_str(&text).map_err(|e| at(Some(e.line()), e.to_string()))
        } else {
            toml::from_str(&text).map_err(|e| {
                let line = e
                    .span()
                    .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
                at(line, e.message().to_string())
            })
        }
    }

    /// The contacts at posture `q`, and the object centre (given, or the contacts' centroid).
    pub fn contacts(
        &self,
        hand: &dyn HandKinematics,
        q: &[f64],
        default_model: ContactModel,
    ) -> Result<(Vec<Contact>, Point3<f64>), GraspError> {
        if self.contact.is_empty() {
            return Err(GraspError::input(
                "contact",
                "no contacts: give at least one [[contact]] with link, point and normal",
            ));
        }
        let links = hand.link_names();
        let mut jac = faer::Mat::<f64>::zeros(6, hand.n_actuators());
        let mut out = Vec::with_capacity(self.contact.len());
        for (i, c) in self.contact.iter().enumerate() {
            let what = format!("contact[{i}]");
            let n = check_contact(&what, &c.point, &c.normal)?;
            if !links.iter().any(|l| l == &c.link) {
                return Err(GraspError::input(
                    format!("{what}.link"),
                    format!(
                        "hand `{}` has no link `{}`; its links are {links:?}",
                        hand.name(),
                        c.link
                    ),
                ));
            }
            let pose = hand.link_kinematics(q, &c.link, jac.as_mut())?;
            out.push(Contact {
                link: c.link.clone(),
                finger: None,
                point: pose * Point3::from(c.point),
                normal: pose.rotation * n,
                model: c.model.unwrap_or(default_model),
                gap: 0.0,
            });
        }
        let centre = match self.object_centre {
            Some(o) => {
                if o.iter().any(|v| !v.is_finite()) {
                    return Err(GraspError::input(
                        "object_centre",
                        format!("expected three finite numbers (metres), found {o:?}"),
                    ));
                }
                Point3::from(o)
            }
            None => centroid(&out),
        };
        Ok((out, centre))
    }
}

/// The centroid of the contact points.
pub fn centroid(contacts: &[Contact]) -> Point3<f64> {
    let mut s = Vector3::zeros();
    for c in contacts {
        s += c.point.coords;
    }
    Point3::from(s / contacts.len().max(1) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tangents_complete_a_right_handed_frame() {
        for n in [Vector3::x(), Vector3::new(0.3, -0.4, 0.866).normalize()] {
            let (t1, t2) = tangents(&n);
            assert!(t1.dot(&n).abs() < 1e-15 && t2.dot(&n).abs() < 1e-15);
            assert!((t1.cross(&t2) - n).norm() < 1e-15);
        }
    }

    #[test]
    fn a_zero_or_nan_normal_is_an_error_naming_it() {
        let e = check_contact("contact[2]", &[0.0; 3], &[0.0; 3]).unwrap_err();
        assert!(e.to_string().contains("contact[2].normal"), "{e}");
        let e = check_contact("contact[0]", &[0.0; 3], &[f64::NAN, 0.0, 1.0]).unwrap_err();
        assert!(e.to_string().contains("non-zero finite"), "{e}");
    }
}
