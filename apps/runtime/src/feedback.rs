//! State feedback in the node: a finger is held where the hand says it stopped.
//!
//! Each step the node gives [`FingerHolds::apply`] the pipeline's command and the hand's latest
//! joint state. A finger that is not held is held when the state says it touches (its reference
//! point's contact bit), or when any of its own actuators lags the last command by more than
//! `tracking_error`, or exerts more than `effort` (`[runtime.feedback]`): its actuators are then
//! commanded to the positions the state reports, and the push (`q_cmd − q` over its actuators)
//! is kept. A held finger stays held until a command opens it: the command's move from the held
//! posture, projected on the push, goes back by more than `release`. It is not caught again until
//! its trigger has cleared. This is the offline
//! close-until-contact step's rule ([`synhand_core::contact::ContactHold`], per finger) driven by
//! the hand's own sensing instead of a known object. Allocates nothing after [`FingerHolds::new`].

use synhand_core::wire::JointState;
use synhand_core::{FeedbackSettings, HandKinematics};

/// The fingers of a target hand and which of them the node holds.
pub struct FingerHolds {
    settings: FeedbackSettings,
    /// Per finger: its reference point (the contact bit) and its own actuators.
    fingers: Vec<(usize, Vec<usize>)>,
    held: Vec<bool>,
    /// Whether a finger may be held again: not until its trigger has been seen clear after a
    /// release (a finger opening off the object is still within the contact tolerance for a
    /// moment, and must not be caught again on the way out).
    armed: Vec<bool>,
    hold_at: Vec<f64>,
    /// Per actuator: how far its command was ahead of its position when its finger was held
    /// (the push, `q_cmd − q`).
    push: Vec<f64>,
    /// Times a finger was held.
    pub holds: u64,
}

impl FingerHolds {
    /// The fingers of `hand` at `start` (its finger chains' own actuators); none for hands
    /// without a kinematic tree, and then nothing is ever held.
    pub fn new(
        hand: &dyn HandKinematics,
        start: &[f64],
        settings: FeedbackSettings,
    ) -> Result<Self, synhand_core::HandError> {
        let fingers: Vec<(usize, Vec<usize>)> = hand
            .finger_chains(start)?
            .into_iter()
            .filter(|c| c.reference_point < 64 && !c.actuators.is_empty())
            .map(|c| (c.reference_point, c.actuators))
            .collect();
        let n = hand.n_actuators();
        Ok(Self {
            settings,
            held: vec![false; fingers.len()],
            armed: vec![true; fingers.len()],
            fingers,
            hold_at: vec![0.0; n],
            push: vec![0.0; n],
            holds: 0,
        })
    }

    /// Bit `i` set: the finger of reference point `i` is held.
    pub fn mask(&self) -> u64 {
        self.fingers
            .iter()
            .zip(&self.held)
            .filter(|(_, h)| **h)
            .fold(0, |m, ((rp, _), _)| m | 1 << rp)
    }

    /// Releases every finger (the input went stale, or the pipeline restarted).
    pub fn release_all(&mut self) {
        self.held.fill(false);
        self.armed.fill(true);
    }

    /// Applies the holds to `command` (the pipeline's, clamped), given the hand's latest state
    /// and the command last sent to it.
    pub fn apply(&mut self, state: Option<&JointState>, last_sent: &[f64], command: &mut [f64]) {
        let pos = state.and_then(|s| s.position.get());
        let pos = pos.filter(|p| p.len() == command.len());
        let effort = state
            .and_then(|s| s.effort.get())
            .filter(|e| e.len() == command.len());
        let contact = state.map_or(0, |s| s.contact);
        for f in 0..self.fingers.len() {
            let (rp, ref acts) = self.fingers[f];
            if self.held[f] {
                // The finger as a whole moves back against its push: the command's move from
                // the held posture, projected on the push, goes back by more than `release`
                // (one joint turning back while the others close on is not opening); where
                // nothing pushed, any move.
                let norm = acts
                    .iter()
                    .map(|&a| self.push[a] * self.push[a])
                    .sum::<f64>()
                    .sqrt();
                let opens = if norm > 1e-9 {
                    acts.iter()
                        .map(|&a| (command[a] - self.hold_at[a]) * self.push[a])
                        .sum::<f64>()
                        / norm
                        < -self.settings.release
                } else {
                    acts.iter()
                        .any(|&a| (command[a] - self.hold_at[a]).abs() > self.settings.release)
                };
                if opens {
                    self.held[f] = false;
                    self.armed[f] = false;
                } else {
                    for &a in acts {
                        command[a] = self.hold_at[a];
                    }
                }
                continue;
            }
            let Some(pos) = pos else { continue };
            let touched = self.settings.contact && contact & (1 << rp) != 0;
            let lags = self
                .settings
                .tracking_error
                .is_some_and(|t| acts.iter().any(|&a| (last_sent[a] - pos[a]).abs() > t));
            let strains = match (self.settings.effort, effort) {
                (Some(t), Some(e)) => acts.iter().any(|&a| e[a].abs() > t),
                _ => false,
            };
            if !(touched || lags || strains) {
                self.armed[f] = true;
                continue;
            }
            if self.armed[f] {
                self.held[f] = true;
                self.holds += 1;
                for &a in acts {
                    self.hold_at[a] = pos[a];
                    self.push[a] = command[a] - pos[a];
                    command[a] = pos[a];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use synhand_core::Section;

    fn hand() -> std::sync::Arc<dyn HandKinematics> {
        let mut r = synhand_core::Registry::new();
        synhand_core::Plugin::build(&TestHands, &mut r);
        r.build_hand(&Section::named(
            synhand_core::SectionKind::Target,
            "two-fingers",
        ))
        .unwrap()
    }

    /// A planar hand of two fingers, two joints each, built from a tree.
    struct TestHands;
    impl synhand_core::Plugin for TestHands {
        fn build(&self, r: &mut synhand_core::Registry) {
            r.register_hand(
                "two-fingers",
                "test",
                Box::new(|_| {
                    use synhand_core::nalgebra::{Isometry3, Vector3};
                    use synhand_core::tree::{TreeJoint, TreeJointKind};
                    let mut b = synhand_core::KinematicTreeBuilder::new("two-fingers");
                    for f in ["a", "b"] {
                        let mut parent = "palm".to_string();
                        for k in 0..2 {
                            let child = format!("{f}{k}");
                            b.joints.push(TreeJoint {
                                name: format!("{f}_j{k}"),
                                kind: TreeJointKind::Revolute,
                                parent: parent.clone(),
                                child: child.clone(),
                                origin: Isometry3::translation(0.0, 0.0, 0.05),
                                axis: Vector3::x(),
                                limits: [-1.0, 2.0],
                                mimic: None,
                            });
                            parent = child;
                        }
                        b.joints.push(TreeJoint {
                            name: format!("{f}_tip_joint"),
                            kind: TreeJointKind::Fixed,
                            parent,
                            child: format!("{f}_tip"),
                            origin: Isometry3::translation(0.0, 0.0, 0.03),
                            axis: Vector3::x(),
                            limits: [0.0, 0.0],
                            mimic: None,
                        });
                    }
                    Ok(std::sync::Arc::new(b.build()?) as _)
                }),
            );
        }
    }

    fn state(pos: &[f64], contact: u64) -> JointState {
        let mut s = JointState::default();
        s.position.set(pos).unwrap();
        s.contact = contact;
        s
    }

    #[test]
    fn a_touching_finger_is_held_until_a_command_opens_it() {
        let h = hand();
        let mut holds =
            FingerHolds::new(h.as_ref(), &[0.0; 4], FeedbackSettings::default()).unwrap();
        assert_eq!(holds.fingers.len(), 2);
        let (fa, fb) = (&holds.fingers[0].1.clone(), &holds.fingers[1].1.clone());
        let rp_a = holds.fingers[0].0;
        // finger a touches at 0.5 rad while the command closes on to 0.8
        let mut cmd = vec![0.8; 4];
        holds.apply(Some(&state(&[0.5; 4], 1 << rp_a)), &[0.7; 4], &mut cmd);
        for &a in fa {
            assert_eq!(cmd[a], 0.5);
        }
        for &a in fb {
            assert_eq!(cmd[a], 0.8, "the other finger goes on");
        }
        assert_eq!(holds.mask(), 1 << rp_a);
        assert_eq!(holds.holds, 1);
        // closing further, or a touch no longer reported: still held
        let mut cmd = vec![1.2; 4];
        holds.apply(Some(&state(&[0.5; 4], 0)), &[0.8; 4], &mut cmd);
        assert!(fa.iter().all(|&a| cmd[a] == 0.5));
        // opening by less than `release`: held; by more: released and the command goes through
        let mut cmd = vec![0.497; 4];
        holds.apply(Some(&state(&[0.5; 4], 0)), &[0.5; 4], &mut cmd);
        assert!(fa.iter().all(|&a| cmd[a] == 0.5));
        let mut cmd = vec![0.3; 4];
        holds.apply(Some(&state(&[0.5; 4], 0)), &[0.5; 4], &mut cmd);
        assert!(fa.iter().all(|&a| cmd[a] == 0.3));
        assert_eq!(holds.mask(), 0);
    }

    #[test]
    fn tracking_error_and_effort_thresholds_hold_too() {
        let h = hand();
        let settings = FeedbackSettings {
            contact: false,
            tracking_error: Some(0.2),
            effort: Some(1.0),
            ..Default::default()
        };
        let mut holds = FingerHolds::new(h.as_ref(), &[0.0; 4], settings).unwrap();
        let (fa, fb) = (holds.fingers[0].1.clone(), holds.fingers[1].1.clone());
        // the contact bit is ignored; finger a lags its command by 0.3
        let mut last = vec![0.5; 4];
        for &a in &fa {
            last[a] = 0.8;
        }
        let mut cmd = vec![0.9; 4];
        holds.apply(Some(&state(&[0.5; 4], u64::MAX)), &last, &mut cmd);
        assert!(fa.iter().all(|&a| cmd[a] == 0.5));
        assert!(fb.iter().all(|&a| cmd[a] == 0.9));
        // finger b strains
        let mut s = state(&[0.5; 4], 0);
        let mut e = vec![0.0; 4];
        e[fb[1]] = -1.5;
        s.effort.set(&e).unwrap();
        let mut cmd = vec![0.9; 4];
        holds.apply(Some(&s), &[0.5; 4], &mut cmd);
        assert!(fb.iter().all(|&a| cmd[a] == 0.5));
        assert_eq!(holds.holds, 2);
        // no state yet: nothing happens
        let mut fresh =
            FingerHolds::new(h.as_ref(), &[0.0; 4], FeedbackSettings::default()).unwrap();
        let mut cmd = vec![0.9; 4];
        fresh.apply(None, &[0.0; 4], &mut cmd);
        assert_eq!(cmd, vec![0.9; 4]);
    }
}
