//! Grasp execution (§IV): from the current parameters to a request's target by linear
//! interpolation in parameter space, each finger stopping at its first contact with the object
//! ([`synhand_core::contact::close_until_contact`]); the result says which digits touched against
//! the request's contact scheme — the feedback the paper gives to higher-level planners.

use crate::source::MuscleSource;
use crate::taxonomy::{Digit, Resolved};
use synhand_core::contact::{close_until_contact, Object};
use synhand_core::HandKinematics;

/// The shipped Shadow URDF gives its proximal and middle phalanges 7 mm cylinders and the thumb's
/// hub a 10 mm sphere (used as they are, see
/// [`FingerChain::capsule_radii`](synhand_core::FingerChain::capsule_radii)); its distal
/// phalanges are meshes, and take their finger's middle-phalanx radius. This default only serves
/// a hand with no round geometry on a finger at all.
pub use synhand_core::contact::DEFAULT_FINGER_RADIUS;

/// What an execution did.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct GraspResult {
    pub grasp: String,
    /// Digits in contact at the end.
    pub touched: Vec<Digit>,
    /// Digits the contact scheme expects.
    pub expected: Vec<Digit>,
    /// `touched == expected`.
    pub success: bool,
    /// The final posture (the hand's actuators).
    pub posture: Vec<f64>,
    /// Per finger (the hand's reference points): the sample at which it stopped on contact.
    pub stopped_at: Vec<Option<usize>>,
    /// Per finger: the pieces of its chain that touched (see
    /// [`Closing::contact_pieces`](synhand_core::contact::Closing::contact_pieces)).
    pub contact_pieces: Vec<Vec<usize>>,
}

/// The digit a Shadow finger chain belongs to, from its actuators' names (TH, FF, MF, RF, LF).
pub fn shadow_digit(hand: &dyn HandKinematics, actuators: &[usize]) -> Option<Digit> {
    let name = &hand.actuators()[*actuators.first()?].name;
    Some(match name.get(..2)? {
        "TH" => Digit::Thumb,
        "FF" => Digit::Index,
        "MF" => Digit::Middle,
        "RF" => Digit::Ring,
        "LF" => Digit::Little,
        _ => return None,
    })
}

/// Executes `request` from parameters `from` with `samples` steps of linear interpolation in
/// parameter space (§IV-A), against `object` (in the hand's base frame), on `hand` driven by
/// `model`. A request with its own contact scheme also says which fingers take part
/// ([`SecondLevel::activations_for`](crate::SecondLevel::activations_for)), along the whole
/// motion. Errors name a bad start or a posture the hand cannot take.
pub fn execute(
    model: &MuscleSource,
    hand: &dyn HandKinematics,
    from: &[f64; 5],
    request: &Resolved,
    object: &Object,
    samples: usize,
) -> Result<GraspResult, String> {
    crate::secondary::check_parameters(from).map_err(|e| format!("start: {e}"))?;
    let digits = request.scheme.then_some(request.contact.as_slice());
    let mut err = None;
    let to = request.parameters;
    let closing = close_until_contact(hand, object, DEFAULT_FINGER_RADIUS, samples, |s, q| {
        let p: [f64; 5] = std::array::from_fn(|k| from[k] + s * (to[k] - from[k]));
        if let Err(e) = model.posture_for(&p, digits, q) {
            err.get_or_insert(e.to_string());
        }
    })
    .map_err(|e| e.to_string())?;
    if let Some(e) = err {
        return Err(e);
    }
    let chains = hand
        .finger_chains(&closing.posture)
        .map_err(|e| e.to_string())?;
    let mut touched: Vec<Digit> = chains
        .iter()
        .zip(&closing.touched)
        .filter(|(_, t)| **t)
        .filter_map(|(c, _)| shadow_digit(hand, &c.actuators))
        .collect();
    touched.sort();
    let mut expected = request.contact.clone();
    expected.sort();
    Ok(GraspResult {
        grasp: request.name.clone(),
        success: touched == expected,
        touched,
        expected,
        posture: closing.posture,
        stopped_at: closing.stopped_at,
        contact_pieces: closing.contact_pieces,
    })
}
