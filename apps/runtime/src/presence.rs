//! Who is on a hand's services: one owner per hand, and crashed peers found whoever cleaned up
//! after them.
//!
//! Both rest on `flock(2)` locks, which the kernel releases when a process dies, however it
//! dies. The files live under `$TMPDIR/synhand/` (`/tmp/synhand/` by default), beside iceoryx2's
//! own `/tmp/iceoryx2/`; like the shared memory they are per machine.
//!
//! - **Owners** ([`Owner::claim`]): the process that publishes a hand's commands (`synhand run`)
//!   and the one that publishes its joint states (`synhand sim-hand` or a driver) each hold an
//!   exclusive lock named after that service. A second one is refused, with the pid, start time
//!   and command line of the running one, and the first drives on untouched. The lock file is
//!   never removed (removing it would let two processes lock two different files of one name);
//!   a stale one left by a crash is simply free.
//! - **Peers** ([`Peer::join`]): every process on a hand's services (node, hand, senders,
//!   monitors) holds a shared marker file while it runs and removes it when it ends normally. A
//!   marker that nobody holds belongs to a process that died. The node's supervisor
//!   ([`dead_peers`]) reports and removes those, which works even when another iceoryx2 process
//!   already removed the dead node's shared memory (iceoryx2 cleans dead nodes up when a node is
//!   created), which left nothing for iceoryx2's own dead-node list to show.

use crate::RuntimeError;
use std::io::{Read, Seek, Write};
use std::os::unix::io::AsRawFd;
use std::path::{Path, PathBuf};

/// The folder of synhand's lock and marker files.
pub fn root() -> PathBuf {
    std::env::temp_dir().join("synhand")
}

/// A service name as one file name: `/` and `%` percent-encoded.
fn file_name(service: &str) -> String {
    let mut s = String::with_capacity(service.len());
    for c in service.chars() {
        match c {
            '/' => s.push_str("%2F"),
            '%' => s.push_str("%25"),
            c => s.push(c),
        }
    }
    s
}

/// `flock` without waiting: `Ok(true)` when taken, `Ok(false)` when another process holds it.
fn try_lock(f: &std::fs::File, exclusive: bool) -> std::io::Result<bool> {
    let op = if exclusive {
        libc::LOCK_EX
    } else {
        libc::LOCK_SH
    } | libc::LOCK_NB;
    // SAFETY: a valid descriptor owned by `f`.
    if unsafe { libc::flock(f.as_raw_fd(), op) } == 0 {
        return Ok(true);
    }
    let e = std::io::Error::last_os_error();
    if e.raw_os_error() == Some(libc::EWOULDBLOCK) {
        Ok(false)
    } else {
        Err(e)
    }
}

/// What a lock or marker file says about the process that holds it.
fn describe_self(role: &str) -> String {
    let started = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let cmd: Vec<String> = std::env::args().collect();
    format!(
        "role={role}\npid={}\nstarted={}\ncommand={}\n",
        std::process::id(),
        utc(started),
        cmd.join(" ")
    )
}

/// `key=value` of a lock or marker file.
fn field<'a>(text: &'a str, key: &str) -> Option<&'a str> {
    text.lines()
        .find_map(|l| l.strip_prefix(key).and_then(|r| r.strip_prefix('=')))
}

/// Seconds since the epoch as `YYYY-MM-DD HH:MM:SS UTC` (the civil-from-days algorithm).
fn utc(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02} UTC",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// The exclusive claim of one process on one service of a hand (its commands or its states).
#[derive(Debug)]
pub struct Owner {
    _file: std::fs::File,
    path: PathBuf,
}

impl Owner {
    /// Claims `service` for this process as `role` (e.g. `synhand run`). Refused while another
    /// process holds it, naming that process.
    pub fn claim(service: &str, role: &str, hand_id: &str) -> Result<Self, RuntimeError> {
        let dir = root().join("owners");
        std::fs::create_dir_all(&dir)
            .map_err(|e| RuntimeError::Other(format!("cannot create {}: {e}", dir.display())))?;
        let path = dir.join(format!("{}.lock", file_name(service)));
        let mut f = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(|e| RuntimeError::Other(format!("cannot open {}: {e}", path.display())))?;
        let io = |e: std::io::Error| RuntimeError::Other(format!("{}: {e}", path.display()));
        if !try_lock(&f, true).map_err(io)? {
            let mut text = String::new();
            let _ = f.read_to_string(&mut text);
            let who = field(&text, "role").unwrap_or("another process");
            let pid = field(&text, "pid").unwrap_or("?");
            let started = field(&text, "started").unwrap_or("at an unknown time");
            let cmd = field(&text, "command").unwrap_or("");
            return Err(RuntimeError::Owned(format!(
                "hand `{hand_id}` already has an owner of '{service}': {who} (pid {pid}, started \
                 {started}{}). One process drives a hand: stop that one first, or run this one \
                 for another hand (--hand-id, or [runtime] hand_id / prefix)",
                if cmd.is_empty() {
                    String::new()
                } else {
                    format!(", `{cmd}`")
                }
            )));
        }
        f.set_len(0).map_err(io)?;
        f.rewind().map_err(io)?;
        f.write_all(describe_self(role).as_bytes()).map_err(io)?;
        f.flush().map_err(io)?;
        Ok(Self { _file: f, path })
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// A process's presence on a hand's services, until it ends; see the module docs.
#[derive(Debug)]
pub struct Peer {
    file: Option<std::fs::File>,
    path: PathBuf,
}

/// The folder of the markers of the hand whose services start with `<prefix>/<hand_id>`.
fn peers_dir(prefix: &str, hand_id: &str) -> PathBuf {
    root()
        .join("peers")
        .join(file_name(&format!("{prefix}/{hand_id}")))
}

impl Peer {
    /// Marks this process present on the hand `prefix`/`hand_id` as `role`.
    pub fn join(prefix: &str, hand_id: &str, role: &str) -> Result<Self, RuntimeError> {
        static N: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let dir = peers_dir(prefix, hand_id);
        std::fs::create_dir_all(&dir)
            .map_err(|e| RuntimeError::Other(format!("cannot create {}: {e}", dir.display())))?;
        let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let path = dir.join(format!("{}-{n}.peer", std::process::id()));
        let io = |e: std::io::Error| RuntimeError::Other(format!("{}: {e}", path.display()));
        // Lock before the text is there: a scanner that opens the file first sees it held.
        let mut f = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(true)
            .open(&path)
            .map_err(io)?;
        if !try_lock(&f, false).map_err(io)? {
            return Err(RuntimeError::Other(format!(
                "{}: locked by another process",
                path.display()
            )));
        }
        f.write_all(describe_self(role).as_bytes()).map_err(io)?;
        Ok(Self {
            file: Some(f),
            path,
        })
    }
}

impl Drop for Peer {
    fn drop(&mut self) {
        // Removed while still locked; a scanner that locks it after this sees it unlinked.
        let _ = std::fs::remove_file(&self.path);
        self.file.take();
    }
}

/// A peer that died without leaving.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DeadPeer {
    pub role: String,
    pub pid: String,
    pub started: String,
}

/// The markers on `prefix`/`hand_id` that no live process holds: peers that died. Each is
/// removed once reported.
pub fn dead_peers(prefix: &str, hand_id: &str) -> Vec<DeadPeer> {
    let mut dead = Vec::new();
    let Ok(entries) = std::fs::read_dir(peers_dir(prefix, hand_id)) else {
        return dead;
    };
    for e in entries.flatten() {
        let path = e.path();
        if path.extension().and_then(|x| x.to_str()) != Some("peer") {
            continue;
        }
        let Ok(mut f) = std::fs::OpenOptions::new().read(true).open(&path) else {
            continue;
        };
        if !try_lock(&f, true).unwrap_or(false) {
            continue; // held: alive
        }
        // Taken: its owner is gone. Unless it left normally and unlinked it meanwhile.
        let unlinked = f.metadata().map(|m| {
            use std::os::unix::fs::MetadataExt;
            m.nlink() == 0
        });
        if unlinked.unwrap_or(true) {
            continue;
        }
        let mut text = String::new();
        let _ = f.read_to_string(&mut text);
        let _ = std::fs::remove_file(&path);
        dead.push(DeadPeer {
            role: field(&text, "role").unwrap_or("a process").to_string(),
            pid: field(&text, "pid").unwrap_or("?").to_string(),
            started: field(&text, "started").unwrap_or("?").to_string(),
        });
    }
    dead
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_formats_known_instants() {
        assert_eq!(utc(0), "1970-01-01 00:00:00 UTC");
        assert_eq!(utc(1_765_843_200 + 3_661), "2025-12-16 01:01:01 UTC");
        assert_eq!(utc(951_782_400), "2000-02-29 00:00:00 UTC");
    }

    #[test]
    fn a_second_owner_is_refused_with_the_first_named_and_a_released_claim_is_free() {
        let service = format!("test-{}/owner/command", std::process::id());
        let a = Owner::claim(&service, "synhand run", "owner").unwrap();
        // flock locks belong to open file descriptions: a second open in this process conflicts
        // as a second process would.
        let e = Owner::claim(&service, "synhand run", "owner")
            .unwrap_err()
            .to_string();
        assert!(e.contains(&format!("pid {}", std::process::id())), "{e}");
        assert!(e.contains("started 20") && e.contains("synhand run"), "{e}");
        drop(a);
        let b = Owner::claim(&service, "synhand run", "owner").unwrap();
        assert!(b.path().exists());
    }

    #[test]
    fn a_marker_nobody_holds_is_a_dead_peer_and_a_left_one_is_not() {
        let prefix = format!("test-{}", std::process::id());
        let alive = Peer::join(&prefix, "peers", "synhand send").unwrap();
        let left = Peer::join(&prefix, "peers", "synhand send").unwrap();
        drop(left);
        // A crashed process: its marker stays, its lock is gone (forget the file, then close
        // its descriptor the way the kernel does at exit).
        let mut crashed = Peer::join(&prefix, "peers", "synhand sim-hand").unwrap();
        drop(crashed.file.take());
        std::mem::forget(crashed);
        let dead = dead_peers(&prefix, "peers");
        assert_eq!(dead.len(), 1, "{dead:?}");
        assert_eq!(dead[0].role, "synhand sim-hand");
        assert_eq!(dead[0].pid, std::process::id().to_string());
        // Reported once.
        assert!(dead_peers(&prefix, "peers").is_empty());
        drop(alive);
        let _ = std::fs::remove_dir_all(peers_dir(&prefix, "peers"));
    }
}
