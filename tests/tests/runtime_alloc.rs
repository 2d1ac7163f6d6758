//! The node's loop stays off the heap. One cycle (wait, receive, check, step, publish) runs under
//! synhand's real-time allocator, which serves iceoryx2's per-sample `Rc` from its fixed pool and
//! counts every heap allocation made inside the loop; the count must stay 0 in both wait modes,
//! on valid inputs, rejected inputs, timer steps and the move to the safe posture.

use std::time::Duration;
use synhand_core::wire::Mode;
use synhand_core::Config;
use synhand_runtime::node::{CycleKind, RuntimeNode};
use synhand_runtime::rt_alloc::{self, LoopGuard, RtAlloc};
use synhand_runtime::send::Sender;

#[global_allocator]
static ALLOC: RtAlloc = RtAlloc;

fn config(wait: &str) -> Config {
    let text = format!(
        "{}\n[runtime]\nprefix = \"alloc{}-{wait}\"\nwait = \"{wait}\"\ninput_timeout_s = 0.01\non_stale = \"safe\"\nsafe_posture = \"midpoint\"\nsafe_speed = 1.0\n",
        synhand::demo::DEMO_CONFIG,
        std::process::id()
    );
    Config::parse(&text, "demo.toml").unwrap()
}

fn check(wait: &str) {
    let cfg = config(wait);
    let mut node = RuntimeNode::configure(&cfg, &synhand::registry(), true).unwrap();
    node.activate().unwrap();
    let mut sender = Sender::connect(&cfg, Duration::from_secs(5)).unwrap();
    let never = || false;
    let nan = [f64::NAN, 0.0];
    let short = [0.1];
    let mut run = || {
        for k in 0..300 {
            let z = [0.5 * (k as f64 * 0.02).sin(), 0.2];
            sender.send(&z).unwrap();
            assert_eq!(node.cycle(&never).unwrap(), CycleKind::Input);
        }
        sender.send(&nan).unwrap();
        assert_eq!(node.cycle(&never).unwrap(), CycleKind::Rejected);
        sender.send(&short).unwrap();
        assert_eq!(node.cycle(&never).unwrap(), CycleKind::Rejected);
        // No input: timer steps, then stale, then the move to the safe posture.
        for _ in 0..40 {
            assert_eq!(node.cycle(&never).unwrap(), CycleKind::Timer);
        }
        assert_eq!(node.mode(), Mode::StaleSafe);
    };
    run(); // warm-up outside the guard: first-step paths, lazily created state
    let pool_before = rt_alloc::pool_allocations();
    let heap_before = rt_alloc::loop_heap_allocations();
    {
        let _g = LoopGuard::enter();
        run();
    }
    let heap = rt_alloc::loop_heap_allocations() - heap_before;
    assert_eq!(heap, 0, "{wait}: {heap} heap allocations in 342 cycles");
    assert_eq!(node.counters().heap_allocations, 0);
    // The pool did serve iceoryx2's per-sample allocations (so the guard was in force).
    assert!(rt_alloc::pool_allocations() - pool_before >= 342);
    let c = node.counters();
    assert_eq!(c.rejected_not_finite, 2);
    assert_eq!(c.rejected_length, 2);
    assert_eq!(c.stale_events, 2);
    node.shutdown().unwrap();
}

#[test]
fn a_cycle_stays_off_the_heap_busy_poll() {
    check("busy-poll");
}

#[test]
fn a_cycle_stays_off_the_heap_blocking() {
    check("blocking");
}

#[test]
fn the_guard_counts_what_the_pool_cannot_serve() {
    let before = rt_alloc::loop_heap_allocations();
    {
        let _g = LoopGuard::enter();
        let big: Vec<u8> = Vec::with_capacity(rt_alloc::BLOCK + 1);
        std::hint::black_box(&big);
        let small: Box<[u8; 16]> = Box::new([1; 16]);
        std::hint::black_box(&small);
    }
    assert_eq!(rt_alloc::loop_heap_allocations() - before, 1);
    assert!(rt_alloc::installed());
}

/// Without inputs a blocking node still steps at its rate: its wait ends on a precise timer
/// (a socket receive timeout, which the listener's own `timed_wait` uses, is rounded up to
/// scheduler ticks and made such a node step at ~130 Hz instead of 1 kHz).
#[test]
fn a_blocking_node_without_inputs_steps_at_its_rate() {
    let cfg = config("blocking");
    let mut cfg = cfg;
    cfg.runtime.prefix = format!("rate{}", std::process::id());
    let mut node = RuntimeNode::configure(&cfg, &synhand::registry(), true).unwrap();
    node.activate().unwrap();
    let never = || false;
    let t0 = std::time::Instant::now();
    for _ in 0..200 {
        assert_eq!(node.cycle(&never).unwrap(), CycleKind::Timer);
    }
    let took = t0.elapsed().as_secs_f64();
    // 200 periods of 1 ms; generous bounds for a shared VM.
    assert!(took > 0.19 && took < 0.6, "200 timer steps took {took} s");
    node.shutdown().unwrap();
}
