//! Grasp execution (§IV): from the current parameters to a request's target by linear
//! interpolation in parameter space, each finger stopping at its first contact with the object
//! ([`synhand_core::contact::close_until_contact`]); the result says which digits touched against
//! the request's contact scheme — the feedback the paper gives to higher-level planners.

use crate::taxonomy::{Digit, Resolved};
use synhand_core::contact::{close_until_contact, Object};
use synhand_core::{HandKinematics, Pipeline};

/// Capsule radius of the Shadow fingers, metres (their phalanges are about 16-20 mm thick).
pub const SHADOW_FINGER_RADIUS: f64 = 0.009;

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
    /// The final posture (the pipeline's source-hand actuators).
    pub posture: Vec<f64>,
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

/// Executes `request` from parameters `from` on the muscle pipeline (source hand: Shadow), with
/// `samples` steps of linear interpolation, against `object`.
pub fn execute(
    pipeline: &mut Pipeline,
    from: &[f64; 5],
    request: &Resolved,
    object: &Object,
    samples: usize,
) -> Result<GraspResult, String> {
    crate::secondary::check_parameters(from).map_err(|e| format!("start: {e}"))?;
    let hand = pipeline.source_hand().clone();
    let n = pipeline.command_layout().len();
    let mut cmd = vec![0.0; n];
    let mut err = None;
    let to = request.parameters;
    let closing = close_until_contact(
        hand.as_ref(),
        object,
        SHADOW_FINGER_RADIUS,
        samples,
        |s, q| {
            let p: [f64; 5] = std::array::from_fn(|k| from[k] + s * (to[k] - from[k]));
            pipeline.reset();
            match pipeline.step(&p, &mut cmd) {
                Ok(_) => q.copy_from_slice(pipeline.source_posture()),
                Err(e) => err = Some(e.to_string()),
            }
        },
    )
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
        .filter_map(|(c, _)| shadow_digit(hand.as_ref(), &c.actuators))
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
    })
}
