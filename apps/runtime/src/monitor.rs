//! The supervisor thread beside a control loop: finds crashed peers (dead iceoryx2 nodes),
//! removes what they left in shared memory, and reports what the loop counted. The loop only
//! stores to atomics, so it never waits for this thread.

use iceoryx2::node::{NodeState, NodeView};
use iceoryx2::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;
use synhand_core::wire::{Counters, Mode};

/// Counters shared between a loop (writer) and the supervisor (reader).
#[derive(Default)]
pub(crate) struct Shared {
    pub dead_peers: AtomicU64,
    pub mode: AtomicU64,
    pub steps: AtomicU64,
    pub accepted: AtomicU64,
    pub not_finite: AtomicU64,
    pub length: AtomicU64,
    pub range: AtomicU64,
    pub foreign: AtomicU64,
    pub step_errors: AtomicU64,
    pub stale: AtomicU64,
    pub heap: AtomicU64,
    pub stop: AtomicBool,
}

impl Shared {
    pub fn store(&self, mode: u32, c: &Counters) {
        let r = Ordering::Relaxed;
        self.mode.store(mode as u64, r);
        self.steps.store(c.steps, r);
        self.accepted.store(c.inputs_accepted, r);
        self.not_finite.store(c.rejected_not_finite, r);
        self.length.store(c.rejected_length, r);
        self.range.store(c.rejected_range, r);
        self.foreign.store(c.rejected_foreign, r);
        self.step_errors.store(c.step_errors, r);
        self.stale.store(c.stale_events, r);
        self.heap.store(c.heap_allocations, r);
    }
}

/// Removes the resources of every dead node; returns the names and pids of those it removed.
pub(crate) fn clean_dead_nodes() -> Vec<(String, u32)> {
    crate::init_logging();
    let mut dead = Vec::new();
    let _ = Node::<ipc::Service>::list(Config::global_config(), |state| {
        if let NodeState::Dead(view) = state {
            let name = view
                .details()
                .as_ref()
                .map(|d| d.name().as_str().to_string())
                .unwrap_or_else(|| "(unnamed)".into());
            let pid = view
                .id()
                .pid::<ipc::Service>()
                .map(|p| p.value() as u32)
                .unwrap_or(0);
            if view.try_remove_stale_resources().is_ok() {
                dead.push((name, pid));
            }
        }
        CallbackProgression::Continue
    });
    dead
}

/// Starts the supervisor of `who` (for messages); it stops when `shared.stop` is set.
pub(crate) fn spawn(
    who: String,
    (prefix, hand_id): (String, String),
    shared: Arc<Shared>,
    quiet: bool,
) -> std::io::Result<JoinHandle<()>> {
    std::thread::Builder::new()
        .name("synhand-supervisor".into())
        .spawn(move || {
            let r = Ordering::Relaxed;
            let mut seen = [0u64; 8];
            let mut mode = 0u64;
            let mut tick = 0u32;
            while !shared.stop.load(r) {
                std::thread::sleep(Duration::from_millis(100));
                tick += 1;
                if tick.is_multiple_of(5) {
                    // A crashed synhand peer of this hand leaves a marker nobody holds, whoever
                    // removed its iceoryx2 node; a dead node of another program is found only
                    // if this supervisor sees it first. Counted once either way (by pid).
                    let nodes = clean_dead_nodes();
                    let markers = crate::presence::dead_peers(&prefix, &hand_id);
                    for m in &markers {
                        shared.dead_peers.fetch_add(1, r);
                        if !quiet {
                            eprintln!(
                                "{who}: peer {} (pid {}, started {}) died; running on",
                                m.role, m.pid, m.started
                            );
                        }
                    }
                    for (name, pid) in nodes {
                        if markers.iter().any(|m| m.pid == pid.to_string()) {
                            continue;
                        }
                        shared.dead_peers.fetch_add(1, r);
                        if !quiet {
                            eprintln!("{who}: peer '{name}' (pid {pid}) died; its shared memory was removed, running on");
                        }
                    }
                }
                if quiet {
                    continue;
                }
                let now = [
                    shared.not_finite.load(r),
                    shared.length.load(r),
                    shared.range.load(r),
                    shared.foreign.load(r),
                    shared.step_errors.load(r),
                    shared.stale.load(r),
                    shared.heap.load(r),
                    shared.accepted.load(r),
                ];
                let what = [
                    "inputs rejected: not finite",
                    "inputs rejected: wrong length",
                    "inputs rejected: out of range",
                    "inputs rejected: another hand, layout or input kind",
                    "steps failed (last command held)",
                    "times the input went stale",
                    "heap allocations in the control loop (the loop must not allocate)",
                ];
                for i in 0..7 {
                    if now[i] != seen[i] {
                        eprintln!("{who}: {} {} (total {})", now[i] - seen[i], what[i], now[i]);
                    }
                }
                seen = now;
                let m = shared.mode.load(r);
                if m != mode {
                    if let Some(md) = Mode::from_code(m as u32) {
                        eprintln!("{who}: mode {}", md.name());
                    }
                    mode = m;
                }
            }
        })
}
