//! `[runtime.realtime]`: what the node asks of Linux for predictable timing
//! ([`RealtimeSettings`]). Two parts, applied where they belong in the lifecycle:
//!
//! - [`hold_process`], at the end of configure: `mlockall` (every page the process has or will
//!   map stays resident) and the `/dev/cpu_dma_latency` request, which lasts while the returned
//!   [`RealtimeGuard`] lives.
//! - [`enter_loop`], on the thread that runs the loop, before its first cycle: `SCHED_FIFO` at
//!   `priority` and the pin to `cpu`. Threads started earlier (the supervisor) keep the default
//!   scheduler.
//!
//! What the kernel refuses (no privilege, no such CPU) is an error naming the field when
//! `required = true`, else a warning on stderr, and the node runs without it.
//!
//! Measured on the development VM (2 vCPUs; `synhand bench-runtime`, README "Latency and
//! rate"): `cpu_dma_latency_us = 0` is what brings a blocking node's wake-up under the goal:
//! the cpuidle driver there (haltpoll) otherwise halts the idle vCPU, and waking it goes through
//! the host.

use crate::RuntimeError;
use std::fs::File;
use std::io::Write;
use synhand_core::RealtimeSettings;

/// Holds the process-wide part of the settings: the PM QoS request ends when this is dropped.
#[derive(Debug, Default)]
pub struct RealtimeGuard {
    pm_qos: Option<File>,
    /// What was applied, for the start-up line.
    applied: Vec<String>,
}

impl RealtimeGuard {
    /// What was applied so far, e.g. `["lock_memory", "cpu_dma_latency_us = 0"]`.
    pub fn applied(&self) -> &[String] {
        &self.applied
    }
}

/// One setting's outcome: applied, or refused (an error when `required`, else a warning).
fn outcome(
    settings: &RealtimeSettings,
    what: String,
    result: std::io::Result<()>,
    applied: &mut Vec<String>,
) -> Result<(), RuntimeError> {
    match result {
        Ok(()) => {
            applied.push(what);
            Ok(())
        }
        Err(e) if settings.required => Err(RuntimeError::Other(format!(
            "[runtime.realtime] {what}: {e}; required = true, so the node does not run without it"
        ))),
        Err(e) => {
            eprintln!("warning: [runtime.realtime] {what}: {e}; running without it");
            Ok(())
        }
    }
}

/// The process-wide settings: memory locking and the PM QoS request. Call once everything is
/// allocated (the end of configure).
pub fn hold_process(settings: &RealtimeSettings) -> Result<RealtimeGuard, RuntimeError> {
    let mut guard = RealtimeGuard::default();
    if let Some(us) = settings.cpu_dma_latency_us {
        let r = hold_cpu_dma_latency(us).map(|f| guard.pm_qos = Some(f));
        outcome(
            settings,
            format!("cpu_dma_latency_us = {us}"),
            r,
            &mut guard.applied,
        )?;
    }
    if settings.lock_memory {
        outcome(
            settings,
            "lock_memory".into(),
            lock_memory(),
            &mut guard.applied,
        )?;
    }
    Ok(guard)
}

/// The per-thread settings, on the calling thread: `SCHED_FIFO` at `priority`, the pin to `cpu`.
/// Returns what was applied.
pub fn enter_loop(settings: &RealtimeSettings) -> Result<Vec<String>, RuntimeError> {
    let mut applied = Vec::new();
    if let Some(cpu) = settings.cpu {
        outcome(
            settings,
            format!("cpu = {cpu}"),
            pin_to_cpu(cpu),
            &mut applied,
        )?;
    }
    if let Some(p) = settings.priority {
        outcome(
            settings,
            format!("priority = {p} (SCHED_FIFO)"),
            fifo_priority(p),
            &mut applied,
        )?;
    }
    Ok(applied)
}

/// Why a busy-polling loop at SCHED_FIFO priority will stall, if it will: the kernel's
/// real-time bandwidth limit (`/proc/sys/kernel/sched_rt_runtime_us` of every
/// `sched_rt_period_us`) stops a real-time thread that never sleeps for the rest of each period
/// (on the development VM: 50 ms pauses once a second or so). `None` when the limit is off (-1).
pub fn busy_fifo_warning() -> Option<String> {
    let read = |f: &str| {
        std::fs::read_to_string(format!("/proc/sys/kernel/{f}"))
            .ok()
            .and_then(|s| s.trim().parse::<i64>().ok())
    };
    let runtime = read("sched_rt_runtime_us")?;
    let period = read("sched_rt_period_us")?;
    (runtime >= 0).then(|| {
        format!(
            "wait = \"busy-poll\" at SCHED_FIFO priority never sleeps, and the kernel throttles \
             real-time threads to {runtime} us of every {period} us (sched_rt_runtime_us): expect \
             pauses of up to {} ms; use wait = \"blocking\" with priority, or no priority",
            (period - runtime) / 1000
        )
    })
}

/// Opens `/dev/cpu_dma_latency` and writes the request (a native-endian `s32` of microseconds,
/// the kernel's binary form); the request holds while the file stays open.
pub fn hold_cpu_dma_latency(us: u32) -> std::io::Result<File> {
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/cpu_dma_latency")
        .map_err(|e| std::io::Error::new(e.kind(), format!("/dev/cpu_dma_latency: {e}")))?;
    f.write_all(&(us.min(i32::MAX as u32) as i32).to_ne_bytes())?;
    Ok(f)
}

/// `mlockall(MCL_CURRENT | MCL_FUTURE)`.
pub fn lock_memory() -> std::io::Result<()> {
    // SAFETY: no pointers; the call only changes how the kernel pages this process.
    let r = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    if r == 0 {
        Ok(())
    } else {
        let e = std::io::Error::last_os_error();
        let hint = match e.raw_os_error() {
            Some(libc::ENOMEM) | Some(libc::EPERM) => {
                " (the memory-lock limit, `ulimit -l`, is below what the process maps, and it lacks CAP_IPC_LOCK)"
            }
            _ => "",
        };
        Err(std::io::Error::new(
            e.kind(),
            format!("mlockall: {e}{hint}"),
        ))
    }
}

/// `SCHED_FIFO` at `priority` for the calling thread.
pub fn fifo_priority(priority: u8) -> std::io::Result<()> {
    let param = libc::sched_param {
        sched_priority: priority as i32,
    };
    // SAFETY: `param` outlives the call; pthread_self() is the calling thread.
    let r = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
    if r == 0 {
        Ok(())
    } else {
        let e = std::io::Error::from_raw_os_error(r);
        let hint = if r == libc::EPERM {
            format!(" (needs CAP_SYS_NICE, or `ulimit -r` of at least {priority})")
        } else {
            String::new()
        };
        Err(std::io::Error::new(
            e.kind(),
            format!("pthread_setschedparam: {e}{hint}"),
        ))
    }
}

/// Pins the calling thread to `cpu`.
pub fn pin_to_cpu(cpu: usize) -> std::io::Result<()> {
    if cpu >= libc::CPU_SETSIZE as usize {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("CPU {cpu} is beyond CPU_SETSIZE"),
        ));
    }
    // SAFETY: a zeroed cpu_set_t is the empty set; CPU_SET stays within it (checked above).
    let set = unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        set
    };
    set_affinity(&set).map_err(|e| {
        let online = std::thread::available_parallelism().map_or(0, |n| n.get());
        std::io::Error::new(
            e.kind(),
            format!(
                "sched_setaffinity to CPU {cpu} ({online} CPUs available to this process): {e}"
            ),
        )
    })
}

/// The calling thread's CPU mask.
fn affinity() -> std::io::Result<libc::cpu_set_t> {
    // SAFETY: a zeroed cpu_set_t is a valid set for the kernel to fill; pid 0 is the calling
    // thread.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) == 0 {
            Ok(set)
        } else {
            Err(std::io::Error::last_os_error())
        }
    }
}

/// Sets the calling thread's CPU mask.
fn set_affinity(set: &libc::cpu_set_t) -> std::io::Result<()> {
    // SAFETY: `set` is a whole cpu_set_t; pid 0 is the calling thread.
    if unsafe { libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), set) } == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

/// The calling thread pinned to one CPU until this is dropped, when it gets back the CPUs it
/// had (the benchmark's own side of a pinned node).
pub struct PinnedThread(Option<libc::cpu_set_t>);

impl PinnedThread {
    /// Pins the calling thread to `cpu`; does nothing when the kernel refuses.
    pub fn to(cpu: usize) -> Self {
        let before = affinity().ok();
        match pin_to_cpu(cpu) {
            Ok(()) => Self(before),
            Err(_) => Self(None),
        }
    }
}

impl Drop for PinnedThread {
    fn drop(&mut self) {
        if let Some(set) = &self.0 {
            let _ = set_affinity(set);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn policy_and_cpus() -> (i32, Vec<usize>) {
        let set = affinity().unwrap();
        // SAFETY: plain queries of the calling thread and of a whole set.
        unsafe {
            let policy = libc::sched_getscheduler(0);
            let cpus = (0..64).filter(|&c| libc::CPU_ISSET(c, &set)).collect();
            (policy, cpus)
        }
    }

    /// On a thread of its own (the test harness's threads keep their scheduling): either the
    /// kernel grants the settings and the thread then runs SCHED_FIFO on CPU 0, or it refuses
    /// and the error names the field.
    #[test]
    fn loop_settings_apply_to_the_calling_thread_or_name_the_field() {
        let settings = RealtimeSettings {
            priority: Some(5),
            cpu: Some(0),
            required: true,
            ..Default::default()
        };
        let (result, after) = std::thread::spawn(move || {
            let r = enter_loop(&settings).map_err(|e| e.to_string());
            (r, policy_and_cpus())
        })
        .join()
        .unwrap();
        match result {
            Ok(applied) => {
                assert_eq!(applied, ["cpu = 0", "priority = 5 (SCHED_FIFO)"]);
                assert_eq!(after.0, libc::SCHED_FIFO);
                assert_eq!(after.1, [0]);
            }
            Err(e) => {
                assert!(e.starts_with("[runtime.realtime] "), "{e}");
                assert!(e.contains("required = true"), "{e}");
            }
        }
        // The harness thread is untouched.
        assert_ne!(policy_and_cpus().0, libc::SCHED_FIFO);
    }

    #[test]
    fn a_cpu_that_does_not_exist_is_refused_or_warned_about() {
        let mut settings = RealtimeSettings {
            cpu: Some(1000),
            required: true,
            ..Default::default()
        };
        let e = std::thread::spawn(move || enter_loop(&settings).map_err(|e| e.to_string()))
            .join()
            .unwrap()
            .unwrap_err();
        assert!(e.contains("cpu = 1000"), "{e}");
        assert!(e.contains("sched_setaffinity to CPU 1000"), "{e}");
        settings = RealtimeSettings {
            cpu: Some(1000),
            ..Default::default()
        };
        let applied = std::thread::spawn(move || enter_loop(&settings).map_err(|e| e.to_string()))
            .join()
            .unwrap()
            .unwrap();
        assert!(applied.is_empty());
    }

    #[test]
    fn the_latency_request_holds_while_the_guard_lives_or_names_the_device() {
        let settings = RealtimeSettings {
            cpu_dma_latency_us: Some(0),
            required: true,
            ..Default::default()
        };
        match hold_process(&settings) {
            Ok(guard) => {
                assert_eq!(guard.applied(), ["cpu_dma_latency_us = 0"]);
                assert!(guard.pm_qos.is_some());
            }
            Err(e) => assert!(e.to_string().contains("/dev/cpu_dma_latency"), "{e}"),
        }
    }
}
