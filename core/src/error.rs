//! Error types shared by every crate of synhand.
//!
//! Every error says *where* (a file, a line, a field, a joint, a plugin) and *what was expected*.
//! None of them is ever turned into a panic by the library.

use std::path::PathBuf;

/// An error in a config file, located by file, line and column, and naming the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}", self.render())]
pub struct ConfigError {
    /// The file the config came from (`<inline>` for configs built from strings).
    pub file: PathBuf,
    /// 1-based line, where known.
    pub line: Option<usize>,
    /// 1-based column, where known.
    pub column: Option<usize>,
    /// The dotted path of the field, e.g. `synergy.components`.
    pub field: Option<String>,
    /// What is wrong and what was expected.
    pub message: String,
}

impl ConfigError {
    /// A config error at a field, with no position yet.
    pub fn field(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            file: PathBuf::from("<inline>"),
            line: None,
            column: None,
            field: Some(field.into()),
            message: message.into(),
        }
    }

    fn render(&self) -> String {
        let mut s = self.file.display().to_string();
        if let Some(l) = self.line {
            s.push_str(&format!(":{l}"));
            if let Some(c) = self.column {
                s.push_str(&format!(":{c}"));
            }
        }
        s.push_str(": ");
        if let Some(f) = &self.field {
            s.push_str(&format!("field `{f}`: "));
        }
        s.push_str(&self.message);
        s
    }
}

/// Errors of hand models: loading, describing and computing kinematics.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HandError {
    /// A model file could not be read or parsed.
    #[error("{file}{}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    Model {
        file: PathBuf,
        line: Option<usize>,
        message: String,
    },
    /// A joint, link or reference point is inconsistent.
    #[error("hand `{hand}`: {message}")]
    Invalid { hand: String, message: String },
    /// A vector or matrix has the wrong size.
    #[error("hand `{hand}`: {what} has length {got}, expected {expected}")]
    Dimension {
        hand: String,
        what: &'static str,
        got: usize,
        expected: usize,
    },
    /// A dynamically loaded hand plugin misbehaved.
    #[error("hand plugin {library}: {message}")]
    Plugin { library: PathBuf, message: String },
}

/// Errors of synergy sources.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SynergyError {
    #[error("synergy source `{source_name}`: {what} has length {got}, expected {expected}")]
    Dimension {
        source_name: String,
        what: &'static str,
        got: usize,
        expected: usize,
    },
    #[error("synergy source `{source_name}`: input {index} ({name}) is {value}, expected a finite value in [{lo}, {hi}]")]
    InputOutOfRange {
        source_name: String,
        index: usize,
        name: String,
        value: f64,
        lo: f64,
        hi: f64,
    },
    #[error("synergy source `{0}` has no inverse (encode is not defined for this method)")]
    NotInvertible(String),
    #[error("synergy source `{source_name}`: {message}")]
    Fit {
        source_name: String,
        message: String,
    },
    #[error("posture table {file}{}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    Table {
        file: PathBuf,
        line: Option<usize>,
        message: String,
    },
    #[error("synergy model {file}: {message}")]
    Model { file: PathBuf, message: String },
    /// A source written outside Rust (a Python class) failed or answered wrongly.
    #[error("synergy source `{source_name}` failed: {message}")]
    Plugin {
        source_name: String,
        message: String,
    },
}

/// Errors of mapping strategies.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MappingError {
    #[error("mapping `{mapping}`: {message}")]
    Invalid { mapping: String, message: String },
    #[error("mapping `{mapping}`: {what} has length {got}, expected {expected}")]
    Dimension {
        mapping: String,
        what: &'static str,
        got: usize,
        expected: usize,
    },
}

/// Errors of one pipeline step. A step that fails produces no command.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StepError {
    #[error("input has length {got}, expected {expected}")]
    InputLength { got: usize, expected: usize },
    #[error("input {index} ({name}) is not finite: {value}")]
    InputNotFinite {
        index: usize,
        name: String,
        value: f64,
    },
    #[error("command buffer has length {got}, expected {expected} (target actuators)")]
    CommandLength { got: usize, expected: usize },
    #[error(transparent)]
    Synergy(#[from] SynergyError),
    #[error(transparent)]
    Mapping(#[from] MappingError),
    #[error(transparent)]
    Hand(#[from] HandError),
    #[error("{stage} produced a non-finite value for `{name}`; no command was issued")]
    NotFinite { stage: &'static str, name: String },
}

/// Any error of synhand, for applications that do not care which layer failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Hand(#[from] HandError),
    #[error(transparent)]
    Synergy(#[from] SynergyError),
    #[error(transparent)]
    Mapping(#[from] MappingError),
    #[error(transparent)]
    Step(#[from] StepError),
    #[error("{path}: {message}")]
    Io { path: PathBuf, message: String },
    /// An error a plugin raised while building from a config section, with where that section is.
    #[error("{location}: {error}")]
    InSection { location: String, error: Box<Error> },
}

impl Error {
    /// An I/O error on a path.
    pub fn io(path: impl Into<PathBuf>, err: impl std::fmt::Display) -> Self {
        Error::Io {
            path: path.into(),
            message: err.to_string(),
        }
    }
}

/// Result alias with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
