//! `synhand sim-hand`: the mock hardware. It subscribes to a hand's commands, moves each actuator
//! as a first-order servo with a speed limit, keeps it inside its position limits, and publishes
//! joint states at `[sim] rate_hz`:
//!
//! q̇ = clamp((q_cmd − q) / τ, −v_max, v_max),  q ← clamp(q + q̇ Δt, lo, hi)
//!
//! A command is used only if it carries this hand's id and actuator layout, has one finite value
//! per actuator and lies inside the limits; any other is counted and ignored. Without a command
//! for `command_timeout_s` the hand holds where it is and says so (`command_stale = 1`).
//!
//! With the config's `[object]`, the object is rigid: a finger whose next position would touch
//! it (its capsules, radii from the hand's collision geometry, at a smaller clearance than now)
//! stays where it is for that tick, so it stops at the surface, within one tick's motion, and
//! never penetrates; moves that do not close on the object (opening) go through. The state then
//! reports the finger in contact (its reference point's bit) while it is blocked or within
//! [`CONTACT_TOLERANCE`] of the surface, and every actuator's effort as a position servo's,
//! `effort_gain · (q_cmd − q)` (`[sim]`).

use crate::{ipc, RuntimeError};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::sync::Arc;
use std::time::Duration;
use synhand_core::contact::{Object, DEFAULT_FINGER_RADIUS};
use synhand_core::wire::{self, Command, Header, JointState, Layout, Services};
use synhand_core::{ActuatorInfo, Config, HandKinematics, Registry, SimSettings};

/// A finger within this gap of the object's surface is reported in contact, metres.
pub const CONTACT_TOLERANCE: f64 = 1e-3;

/// The object the simulated fingers stop on, and each finger's capsules.
struct SimObject {
    object: Object,
    /// Per finger: its reference point, its own actuators, its capsule radii.
    fingers: Vec<(usize, Vec<usize>, Vec<f64>)>,
    /// Per finger: its clearance now, metres.
    clearance: Vec<f64>,
}

/// Counters of the simulated hand.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SimCounters {
    pub ticks: u64,
    pub commands: u64,
    pub rejected: u64,
    pub stale_events: u64,
}

/// A configured simulated hand.
pub struct SimHand {
    hand: Arc<dyn HandKinematics>,
    actuators: Vec<ActuatorInfo>,
    settings: SimSettings,
    hand_id: String,
    command_sub: Subscriber<ipc::Service, Command, ()>,
    state_pub: Publisher<ipc::Service, JointState, ()>,
    _iox: Node<ipc::Service>,
    header: Header,
    q: Vec<f64>,
    v: Vec<f64>,
    q_cmd: Vec<f64>,
    joints: Vec<f64>,
    q_next: Vec<f64>,
    effort: Vec<f64>,
    contact: u64,
    object: Option<SimObject>,
    msg: JointState,
    command_seq: u64,
    last_command_ns: u64,
    stale: bool,
    counters: SimCounters,
    _owner: crate::presence::Owner,
    _peer: crate::presence::Peer,
}

impl SimHand {
    /// Builds the config's target hand (the source hand when there is no `[target]`) and opens
    /// its command and state services.
    pub fn configure(config: &Config, registry: &Registry) -> Result<Self, RuntimeError> {
        let hand = registry.build_hand(&config.target)?;
        let hand_id = crate::hand_id(config);
        let services = Services::new(&config.runtime, &hand_id);
        let q = crate::check_sim(config, hand.as_ref())?;
        let actuators = hand.actuators().to_vec();
        let names: Vec<&str> = actuators.iter().map(|a| a.name.as_str()).collect();
        let layout = Layout::new(&hand_id, &names);
        let settings = config.sim.clone();
        // One hand publishes this hand's states: a second sim-hand (or driver) is refused.
        let owner = crate::presence::Owner::claim(&services.state, "synhand sim-hand", &hand_id)?;
        let peer =
            crate::presence::Peer::join(&config.runtime.prefix, &hand_id, "synhand sim-hand")?;
        crate::monitor::clean_dead_nodes();
        let iox = crate::iox_node("synhand-sim", &hand_id)?;
        let command_sub = crate::subscriber::<Command>(
            &iox,
            &services.command,
            &layout,
            wire::COMMAND_QOS,
            wire::HAND_COMMAND_BUFFER,
        )?;
        let state_pub =
            crate::publisher::<JointState>(&iox, &services.state, &layout, wire::MONITOR_QOS)?;
        let n = actuators.len();
        let nj = hand.joints().len();
        let object = match &config.object {
            None => None,
            Some(o) => {
                let chains = hand.finger_chains(&q).map_err(synhand_core::Error::from)?;
                let fingers: Vec<(usize, Vec<usize>, Vec<f64>)> = chains
                    .iter()
                    .filter(|c| c.reference_point < 64)
                    .map(|c| {
                        (
                            c.reference_point,
                            c.actuators.clone(),
                            c.capsule_radii(DEFAULT_FINGER_RADIUS),
                        )
                    })
                    .collect();
                let clearance = chains
                    .iter()
                    .filter(|c| c.reference_point < 64)
                    .zip(&fingers)
                    .map(|(c, f)| o.clearance(&c.points, &f.2))
                    .collect();
                Some(SimObject {
                    object: *o,
                    fingers,
                    clearance,
                })
            }
        };
        Ok(Self {
            header: layout.header(),
            q_cmd: q.clone(),
            q,
            v: vec![0.0; n],
            joints: vec![0.0; nj],
            q_next: vec![0.0; n],
            effort: vec![0.0; n],
            contact: 0,
            object,
            hand,
            actuators,
            settings,
            hand_id,
            command_sub,
            state_pub,
            _iox: iox,
            msg: JointState::default(),
            command_seq: 0,
            last_command_ns: 0,
            stale: true,
            counters: SimCounters::default(),
            _owner: owner,
            _peer: peer,
        })
    }

    pub fn hand_id(&self) -> &str {
        &self.hand_id
    }
    pub fn positions(&self) -> &[f64] {
        &self.q
    }
    pub fn counters(&self) -> SimCounters {
        self.counters
    }

    /// Runs the servo at `[sim] rate_hz` until `stop()`.
    pub fn run(&mut self, stop: impl Fn() -> bool) -> Result<(), RuntimeError> {
        let period = (1e9 / self.settings.rate_hz) as u64;
        let mut next = wire::monotonic_ns();
        while !stop() {
            self.tick(period as f64 * 1e-9)?;
            next += period;
            let now = wire::monotonic_ns();
            if next > now {
                std::thread::sleep(Duration::from_nanos(next - now));
            } else {
                next = now;
            }
        }
        Ok(())
    }

    fn accept(&self, c: &Command) -> bool {
        if c.header.hand != self.header.hand || c.header.layout != self.header.layout {
            return false;
        }
        let Some(v) = c.values.get() else {
            return false;
        };
        v.len() == self.actuators.len()
            && v.iter()
                .zip(&self.actuators)
                .all(|(&x, a)| x.is_finite() && x >= a.limits[0] && x <= a.limits[1])
    }

    /// Bit `i` set: the finger of reference point `i` touches the object.
    pub fn contact(&self) -> u64 {
        self.contact
    }

    /// Each finger's clearance to the object (reference point, metres); empty without one.
    pub fn clearances(&self) -> Vec<(usize, f64)> {
        self.object
            .as_ref()
            .map(|o| {
                o.fingers
                    .iter()
                    .map(|f| f.0)
                    .zip(o.clearance.iter().copied())
                    .collect()
            })
            .unwrap_or_default()
    }

    /// One servo step of `dt` seconds; publishes the joint state. Allocates nothing without an
    /// object; with one, the finger chains of the next posture (one `finger_chains` call).
    pub fn tick(&mut self, dt: f64) -> Result<(), RuntimeError> {
        let now = wire::monotonic_ns();
        while let Ok(Some(sample)) = self.command_sub.receive() {
            if self.accept(&sample) {
                if let Some(v) = sample.values.get() {
                    self.q_cmd.copy_from_slice(v);
                }
                self.command_seq = sample.header.seq;
                self.last_command_ns = now;
                self.counters.commands += 1;
                self.stale = false;
            } else {
                self.counters.rejected += 1;
            }
        }
        let timeout = (self.settings.command_timeout_s * 1e9) as u64;
        if !self.stale && now.saturating_sub(self.last_command_ns) > timeout {
            self.stale = true;
            self.counters.stale_events += 1;
            // Hold where the hand is.
            self.q_cmd.copy_from_slice(&self.q);
        }
        let tau = self.settings.time_constant_s;
        let vmax = self.settings.max_velocity;
        for i in 0..self.q.len() {
            let v = ((self.q_cmd[i] - self.q[i]) / tau).clamp(-vmax, vmax);
            let lim = self.actuators[i].limits;
            self.q_next[i] = (self.q[i] + v * dt).clamp(lim[0], lim[1]);
        }
        self.contact = 0;
        if let Some(o) = &mut self.object {
            let chains = self
                .hand
                .finger_chains(&self.q_next)
                .map_err(synhand_core::Error::from)?;
            for (k, c) in chains.iter().filter(|c| c.reference_point < 64).enumerate() {
                let (rp, acts, radii) = &o.fingers[k];
                let next = o.object.clearance(&c.points, radii);
                let blocked = next <= 0.0 && next < o.clearance[k];
                if blocked {
                    for &a in acts {
                        self.q_next[a] = self.q[a];
                    }
                } else {
                    o.clearance[k] = next;
                }
                if blocked || o.clearance[k] <= CONTACT_TOLERANCE {
                    self.contact |= 1 << rp;
                }
            }
        }
        for i in 0..self.q.len() {
            self.v[i] = (self.q_next[i] - self.q[i]) / dt;
            self.q[i] = self.q_next[i];
            self.effort[i] = self.settings.effort_gain * (self.q_cmd[i] - self.q[i]);
        }
        let _ = self.hand.joint_positions(&self.q, &mut self.joints);
        self.counters.ticks += 1;
        self.msg.header = self.header;
        self.msg.header.seq = self.counters.ticks;
        self.msg.header.stamp_ns = now;
        self.msg.command_seq = self.command_seq;
        self.msg.command_stale = self.stale as u32;
        let _ = self.msg.position.set(&self.q);
        let _ = self.msg.velocity.set(&self.v);
        let _ = self.msg.joints.set(&self.joints);
        let _ = self.msg.effort.set(&self.effort);
        self.msg.contact = self.contact;
        self.state_pub
            .send_copy(self.msg)
            .map_err(ipc("publishing the joint state"))?;
        Ok(())
    }
}
