//! Progress of long jobs (GPLVM fits, EMG-LTI order selection, grasp generation), reported to
//! whatever the application installs: the `synhand` binary draws a progress bar on a terminal
//! and nothing otherwise; a library user gets nothing unless it sets a factory. One mechanism for
//! every job, so that a new long job needs only [`start`] and [`Progress::tick`].

use std::sync::OnceLock;

/// Reports one job's steps: `(steps done, a short message)`.
pub type Sink = Box<dyn FnMut(u64, &str) + Send>;

/// Makes the sink of a job, given its name and its number of steps.
pub type Factory = Box<dyn Fn(&str, u64) -> Sink + Send + Sync>;

static FACTORY: OnceLock<Factory> = OnceLock::new();

/// Installs the factory; the first call wins (the application's, at start-up).
pub fn set_factory(f: Factory) {
    let _ = FACTORY.set(f);
}

/// A job in progress; reports nothing when no factory is installed.
pub struct Progress {
    sink: Option<Sink>,
    total: u64,
}

/// Starts reporting the job `name` of `total` steps.
pub fn start(name: &str, total: u64) -> Progress {
    Progress {
        sink: FACTORY.get().map(|f| f(name, total)),
        total,
    }
}

impl Progress {
    /// `done` of the job's steps are done.
    pub fn tick(&mut self, done: u64, message: &str) {
        if let Some(s) = self.sink.as_mut() {
            s(done.min(self.total), message);
        }
    }

    /// Whether anything receives the reports (to skip formatting messages otherwise).
    pub fn shown(&self) -> bool {
        self.sink.is_some()
    }
}

impl Drop for Progress {
    /// A job that ends, early or not, ends its report.
    fn drop(&mut self) {
        let total = self.total;
        if let Some(s) = self.sink.as_mut() {
            s(total, "");
        }
    }
}
