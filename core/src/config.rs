//! The config file: TOML through serde, read in three phases.
//!
//! 1. **Parse**: the file must be TOML with the sections below and nothing else.
//! 2. **Check names**: every `hand = "..."` and `method = "..."` must be registered
//!    ([`Registry`](crate::registry::Registry)); an unknown name lists the known ones.
//! 3. **Build**: each plugin reads the rest of its section into its own parameter struct
//!    (`deny_unknown_fields`), and the pipeline checks sizes across the pieces.
//!
//! Every error names the file, the line and the field.
//!
//! ```toml
//! [source]                 # the hand the synergies live on
//! hand = "xu-prosthetic"
//!
//! [synergy]                # the synergy method and its parameters
//! method = "pca"
//! dataset = "xu2015"
//! components = 2
//!
//! [target]                 # the robot hand that receives commands (default: the source hand)
//! hand = "allegro"
//!
//! [mapping]                # source motion -> target motion (default: identity)
//! method = "joint-to-joint"
//!
//! [pipeline]
//! rate_hz = 1000.0
//!
//! [object]                 # optional: what close-until-contact steps close on, in the
//! shape = "sphere"         # target hand's base frame (see contact::ObjectSettings)
//! radius = 0.03
//! xyz = [0.05, 0.0, 0.1]
//! ```
//!
//! `[runtime]` and `[sim]` configure `synhand run` and `synhand sim-hand`
//! ([`RuntimeSettings`](crate::runtime::RuntimeSettings), [`SimSettings`](crate::runtime::SimSettings)).

use crate::error::ConfigError;
use serde::de::{
    DeserializeOwned, DeserializeSeed, IgnoredAny, IntoDeserializer, MapAccess, Visitor,
};
use serde::Deserialize;
use std::cell::RefCell;
use std::collections::BTreeMap;
use std::marker::PhantomData;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// Settings of the pipeline itself.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PipelineSettings {
    /// Control rate in Hz; one step lasts `1 / rate_hz` seconds.
    #[serde(default = "default_rate")]
    pub rate_hz: f64,
    /// The posture the target hand starts from: `"zero"` (every actuator at 0, clamped into its
    /// limits; the default), `"midpoint"` (the middle of each actuator's range), or a list of
    /// values in the target's actuator order (radians).
    #[serde(default)]
    pub initial_target: InitialPosture,
    /// The fastest any target actuator may move, rad/s (m/s for prismatic ones), or no bound
    /// (the default). A step whose command would move a joint further than `max_joint_speed / rate_hz`
    /// from the last command moves it that far and no further (from `initial_target` at the
    /// first step); velocity-level mappings go on from the command actually sent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_joint_speed: Option<f64>,
}

/// A starting posture, by name or by value.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(untagged)]
pub enum InitialPosture {
    Named(NamedPosture),
    Values(Vec<f64>),
}

/// Named starting postures.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum NamedPosture {
    Zero,
    Midpoint,
}

impl Default for InitialPosture {
    fn default() -> Self {
        InitialPosture::Named(NamedPosture::Zero)
    }
}

impl InitialPosture {
    /// The posture for a hand with these actuators, clamped into the limits; `Err` names the
    /// expected length when a list has the wrong one.
    pub fn resolve(&self, actuators: &[crate::hand::ActuatorInfo]) -> Result<Vec<f64>, String> {
        let mut q: Vec<f64> = match self {
            InitialPosture::Named(NamedPosture::Zero) => vec![0.0; actuators.len()],
            InitialPosture::Named(NamedPosture::Midpoint) => actuators
                .iter()
                .map(|a| {
                    let m = 0.5 * (a.limits[0] + a.limits[1]);
                    if m.is_finite() {
                        m
                    } else {
                        0.0
                    }
                })
                .collect(),
            InitialPosture::Values(v) => {
                if v.len() != actuators.len() {
                    return Err(format!(
                        "expected {} values (one per target actuator), found {}",
                        actuators.len(),
                        v.len()
                    ));
                }
                if v.iter().any(|x| !x.is_finite()) {
                    return Err("values must be finite".into());
                }
                v.clone()
            }
        };
        crate::hand::clamp_to_limits(actuators, &mut q);
        Ok(q)
    }
}

fn default_rate() -> f64 {
    1000.0
}

impl Default for PipelineSettings {
    fn default() -> Self {
        Self {
            rate_hz: default_rate(),
            initial_target: InitialPosture::default(),
            max_joint_speed: None,
        }
    }
}

/// The four component sections of a config.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum SectionKind {
    Source,
    Synergy,
    Mapping,
    Target,
}

impl SectionKind {
    /// The TOML table name.
    pub fn key(self) -> &'static str {
        match self {
            SectionKind::Source => "source",
            SectionKind::Synergy => "synergy",
            SectionKind::Mapping => "mapping",
            SectionKind::Target => "target",
        }
    }
    /// The field that names the plugin.
    pub fn tag(self) -> &'static str {
        match self {
            SectionKind::Source | SectionKind::Target => "hand",
            SectionKind::Synergy | SectionKind::Mapping => "method",
        }
    }
}

/// One component section: the plugin it names and the text to read its parameters from.
#[derive(Debug, Clone)]
pub struct Section {
    pub kind: SectionKind,
    /// The plugin name (`hand = "..."` or `method = "..."`).
    pub name: String,
    /// Byte span of the name in the file (for errors).
    pub name_span: Option<Range<usize>>,
    doc: Arc<ConfigText>,
    /// `false` when the section was absent and is implied (target = source, mapping = identity).
    pub explicit: bool,
    resolved: Arc<Mutex<BTreeMap<SectionKind, toml::Value>>>,
    /// For an implied target, the source section it copies.
    alias: Option<SectionKind>,
}

#[derive(Debug)]
struct ConfigText {
    file: PathBuf,
    text: String,
}

impl ConfigText {
    fn error_at(
        &self,
        span: Option<Range<usize>>,
        field: Option<String>,
        message: impl Into<String>,
    ) -> ConfigError {
        let (line, column) = match span {
            Some(s) => {
                let (l, c) = line_col(&self.text, s.start);
                (Some(l), Some(c))
            }
            None => (None, None),
        };
        ConfigError {
            file: self.file.clone(),
            line,
            column,
            field,
            message: message.into(),
        }
    }
}

/// 1-based line and column of a byte offset.
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before
        .rsplit('\n')
        .next()
        .map(|s| s.chars().count())
        .unwrap_or(0)
        + 1;
    (line, col)
}

impl Section {
    /// The config file this section came from.
    pub fn file(&self) -> &Path {
        &self.doc.file
    }

    /// The directory relative paths in this section are resolved against.
    pub fn base_dir(&self) -> PathBuf {
        match self.doc.file.parent() {
            Some(p) if !p.as_os_str().is_empty() && self.doc.file != Path::new("<inline>") => {
                p.to_path_buf()
            }
            _ => PathBuf::from("."),
        }
    }

    /// Resolves a path from this section: relative paths are relative to the config file.
    pub fn resolve_path(&self, p: &str) -> PathBuf {
        let p = Path::new(p);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.base_dir().join(p)
        }
    }

    /// Reads the JSON model file that `field` names (`path`, relative to the config), as `what`
    /// (for the message): an error at `field` names the file, and the line for a bad document.
    pub fn read_json_model<T: DeserializeOwned>(
        &self,
        field: &str,
        path: &str,
        what: &str,
    ) -> Result<T, ConfigError> {
        let path = self.resolve_path(path);
        let text = crate::output::read_input(&path)
            .map_err(|e| self.error(field, format!("cannot read {}: {e}", path.display())))?;
        serde_json::from_str(&text).map_err(|e| {
            self.error(
                field,
                format!("{}:{}: not {what}: {e}", path.display(), e.line()),
            )
        })
    }

    /// A config error in this section at `field` (its line is looked up in the file).
    pub fn error(&self, field: &str, message: impl Into<String>) -> ConfigError {
        let key = self.alias.unwrap_or(self.kind).key();
        let span = find_field_span(&self.doc.text, key, field);
        self.doc
            .error_at(span, Some(format!("{key}.{field}")), message)
    }

    /// `file:line: [section] tag = "name"`, for errors raised while building this section.
    pub fn location(&self) -> String {
        let key = self.alias.unwrap_or(self.kind).key();
        let line = self
            .name_span
            .as_ref()
            .map(|s| format!(":{}", line_col(&self.doc.text, s.start).0))
            .unwrap_or_default();
        format!(
            "{}{line}: [{key}] {} = \"{}\"",
            self.doc.file.display(),
            self.kind.tag(),
            self.name
        )
    }

    /// Wraps an error raised while building this section with [`location`](Self::location);
    /// config errors already say where they are and pass through.
    pub fn locate(&self, e: crate::error::Error) -> crate::error::Error {
        match e {
            crate::error::Error::Config(_) | crate::error::Error::InSection { .. } => e,
            other => crate::error::Error::InSection {
                location: self.location(),
                error: Box::new(other),
            },
        }
    }

    /// The file's text (for locating fields).
    pub fn text(&self) -> &str {
        &self.doc.text
    }

    /// A config error about the plugin name of this section.
    pub fn name_error(&self, message: impl Into<String>) -> ConfigError {
        let key = self.alias.unwrap_or(self.kind).key();
        self.doc.error_at(
            self.name_span.clone(),
            Some(format!("{key}.{}", self.kind.tag())),
            message,
        )
    }

    /// Refuses every field of this section when its plugin read no parameters: a plugin that
    /// takes none must not silently ignore a misspelt or misplaced one. Called by the
    /// [`Registry`](crate::Registry) after each builder.
    pub fn refuse_unread_params(&self) -> Result<(), ConfigError> {
        let read = self
            .resolved
            .lock()
            .map(|r| r.contains_key(&self.kind))
            .unwrap_or(true);
        if read {
            return Ok(());
        }
        self.params::<crate::schema::NoParams>()
            .map(|_| ())
            .map_err(|mut e| {
                e.message = format!("{} (`{}` takes no parameters)", e.message, self.name);
                e
            })
    }

    /// Reads the plugin's parameters: the whole section except the name field.
    ///
    /// `T` should use `#[serde(deny_unknown_fields)]`; errors carry the line of the offending
    /// field. The parameters, with defaults filled in, are recorded for [`Config::resolved`].
    pub fn params<T: DeserializeOwned + serde::Serialize>(&self) -> Result<T, ConfigError> {
        let key = self.alias.unwrap_or(self.kind).key();
        let tag = self.kind.tag();
        let last_key = RefCell::new(None::<(String, Range<usize>)>);
        let result: Result<T, toml::de::Error> = if self.explicit || self.alias.is_some() {
            let de = toml::de::Deserializer::parse(&self.doc.text)
                .map_err(|e| self.doc.error_at(e.span(), None, e.message().to_string()))?;
            SectionSeed::<T> {
                section: key,
                tag,
                last_key: &last_key,
                _p: PhantomData,
            }
            .deserialize(de)
            .and_then(|o| match o {
                Some(v) => Ok(v),
                None => T::deserialize(toml::Value::Table(Default::default()))
                    .map_err(<toml::de::Error as serde::de::Error>::custom),
            })
        } else {
            T::deserialize(toml::Value::Table(Default::default()))
                .map_err(<toml::de::Error as serde::de::Error>::custom)
        };
        match result {
            Ok(v) => {
                if let Ok(mut val) = toml::Value::try_from(&v) {
                    if let toml::Value::Table(t) = &mut val {
                        t.insert(tag.to_string(), toml::Value::String(self.name.clone()));
                    }
                    if let Ok(mut r) = self.resolved.lock() {
                        r.insert(self.kind, val);
                    }
                }
                Ok(v)
            }
            Err(e) => {
                let msg = e.message().to_string();
                // Unknown fields are reported by the field visitor, which has no span: use the
                // span of the key that was being read.
                let (span, field) =
                    match (msg.starts_with("unknown field"), last_key.borrow().clone()) {
                        (true, Some((k, s))) => (Some(s), Some(format!("{key}.{k}"))),
                        _ => {
                            let f = last_key
                                .borrow()
                                .as_ref()
                                .map(|(k, _)| format!("{key}.{k}"));
                            (
                                e.span().or_else(|| find_section_span(&self.doc.text, key)),
                                f,
                            )
                        }
                    };
                Err(self.doc.error_at(span, field, msg))
            }
        }
    }
}

/// Finds the span of `field` in section `[section]` (best effort, for error positions).
/// `section.key` of the `key = value` line holding byte `offset`, under its `[section]` header.
fn field_at(text: &str, offset: usize) -> Option<String> {
    let mut section = None;
    let mut start = 0;
    for line in text.split_inclusive('\n') {
        let t = line.trim();
        if t.starts_with('[') {
            section = t
                .trim_start_matches('[')
                .split(']')
                .next()
                .map(|s| s.trim().to_string());
        }
        if offset < start + line.len() {
            let (key, _) = t.split_once('=')?;
            let key = key.trim().trim_matches('"');
            return Some(match section {
                Some(s) => format!("{s}.{key}"),
                None => key.to_string(),
            });
        }
        start += line.len();
    }
    None
}

fn find_field_span(text: &str, section: &str, field: &str) -> Option<Range<usize>> {
    let mut in_section = false;
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        let t = line.trim();
        if t.starts_with('[') {
            let name = t
                .trim_start_matches('[')
                .split(']')
                .next()
                .unwrap_or("")
                .trim();
            in_section = name == section || name.starts_with(&format!("{section}."));
        } else if in_section {
            let k = t.split('=').next().unwrap_or("").trim().trim_matches('"');
            if k == field {
                let start = offset + line.find(field).unwrap_or(0);
                return Some(start..start + field.len());
            }
        }
        offset += line.len();
    }
    find_section_span(text, section)
}

fn find_section_span(text: &str, section: &str) -> Option<Range<usize>> {
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        let t = line.trim();
        if t.starts_with('[')
            && t.trim_start_matches('[').split(']').next().map(str::trim) == Some(section)
        {
            return Some(offset..offset + line.trim_end().len());
        }
        offset += line.len();
    }
    None
}

struct SectionSeed<'a, T> {
    section: &'static str,
    tag: &'static str,
    last_key: &'a RefCell<Option<(String, Range<usize>)>>,
    _p: PhantomData<T>,
}

impl<'de, T: Deserialize<'de>> DeserializeSeed<'de> for SectionSeed<'_, T> {
    type Value = Option<T>;
    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<Option<T>, D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de, T: Deserialize<'de>> Visitor<'de> for SectionSeed<'_, T> {
    type Value = Option<T>;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(f, "a config table")
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Option<T>, A::Error> {
        let mut out = None;
        while let Some(k) = map.next_key::<String>()? {
            if k == self.section {
                out = Some(map.next_value_seed(StripTag::<T> {
                    tag: self.tag,
                    last_key: self.last_key,
                    _p: PhantomData,
                })?);
            } else {
                map.next_value::<IgnoredAny>()?;
            }
        }
        Ok(out)
    }
}

struct StripTag<'a, T> {
    tag: &'static str,
    last_key: &'a RefCell<Option<(String, Range<usize>)>>,
    _p: PhantomData<T>,
}

impl<'de, T: Deserialize<'de>> DeserializeSeed<'de> for StripTag<'_, T> {
    type Value = T;
    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<T, D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de, T: Deserialize<'de>> Visitor<'de> for StripTag<'_, T> {
    type Value = T;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(f, "a table")
    }
    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<T, A::Error> {
        T::deserialize(serde::de::value::MapAccessDeserializer::new(FilterTag {
            inner: map,
            tag: self.tag,
            last_key: self.last_key,
        }))
    }
}

struct FilterTag<'a, A> {
    inner: A,
    tag: &'static str,
    last_key: &'a RefCell<Option<(String, Range<usize>)>>,
}

impl<'de, A: MapAccess<'de>> MapAccess<'de> for FilterTag<'_, A> {
    type Error = A::Error;
    fn next_key_seed<K: DeserializeSeed<'de>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, A::Error> {
        loop {
            match self.inner.next_key::<toml::Spanned<String>>()? {
                None => return Ok(None),
                Some(k) if k.get_ref() == self.tag => {
                    self.inner.next_value::<IgnoredAny>()?;
                }
                Some(k) => {
                    let span = k.span();
                    let k = k.into_inner();
                    *self.last_key.borrow_mut() = Some((k.clone(), span));
                    return seed.deserialize(k.into_deserializer()).map(Some);
                }
            }
        }
    }
    fn next_value_seed<V: DeserializeSeed<'de>>(&mut self, seed: V) -> Result<V::Value, A::Error> {
        self.inner.next_value_seed(seed)
    }
}

/// The ranges of the settings sections (see [`Config::check_settings`]).
fn check_settings(
    doc: &ConfigText,
    pipeline: &PipelineSettings,
    runtime: &crate::runtime::RuntimeSettings,
    sim: &crate::runtime::SimSettings,
    ros2: &crate::runtime::Ros2Settings,
    zenoh: &crate::runtime::ZenohSettings,
    grasp: &crate::grasp::GraspSettings,
) -> Result<(), ConfigError> {
    let text = &doc.text;
    let pipeline_check = || -> Result<(), (&'static str, String)> {
        crate::runtime::in_range("rate_hz", pipeline.rate_hz, 1e-3, 1e6, "Hz")?;
        if let InitialPosture::Values(v) = &pipeline.initial_target {
            if v.iter().any(|x| !x.is_finite()) {
                return Err((
                    "initial_target",
                    format!("expected finite values (radians), found {v:?}"),
                ));
            }
        }
        if let Some(v) = pipeline.max_joint_speed {
            crate::runtime::in_range("max_joint_speed", v, 1e-9, 1e6, "rad/s")?;
        }
        Ok(())
    };
    for (section, check) in [
        ("pipeline", pipeline_check()),
        ("runtime", runtime.check()),
        ("runtime.realtime", runtime.realtime.check()),
        ("sim", sim.check()),
        ("ros2", ros2.check()),
        ("zenoh", zenoh.check()),
        ("grasp", grasp.check()),
    ] {
        if let Err((field, message)) = check {
            let (section, field) = match field.split_once('.') {
                Some((sub, f)) => (format!("{section}.{sub}"), f),
                None => (section.to_string(), field),
            };
            return Err(doc.error_at(
                find_field_span(text, &section, field),
                Some(format!("{section}.{field}")),
                message,
            ));
        }
    }
    Ok(())
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawConfig {
    source: toml::Spanned<BTreeMap<String, toml::Spanned<toml::Value>>>,
    synergy: toml::Spanned<BTreeMap<String, toml::Spanned<toml::Value>>>,
    #[serde(default)]
    mapping: Option<toml::Spanned<BTreeMap<String, toml::Spanned<toml::Value>>>>,
    #[serde(default)]
    target: Option<toml::Spanned<BTreeMap<String, toml::Spanned<toml::Value>>>>,
    #[serde(default)]
    pipeline: PipelineSettings,
    #[serde(default)]
    runtime: crate::runtime::RuntimeSettings,
    #[serde(default)]
    sim: crate::runtime::SimSettings,
    #[serde(default)]
    ros2: crate::runtime::Ros2Settings,
    #[serde(default)]
    zenoh: crate::runtime::ZenohSettings,
    #[serde(default)]
    object: Option<crate::contact::ObjectSettings>,
    #[serde(default)]
    grasp: crate::grasp::GraspSettings,
}

/// A parsed config: four sections and the pipeline settings.
#[derive(Debug, Clone)]
pub struct Config {
    pub source: Section,
    pub synergy: Section,
    pub mapping: Section,
    pub target: Section,
    pub pipeline: PipelineSettings,
    /// How `synhand run` behaves on the bus (`[runtime]`).
    pub runtime: crate::runtime::RuntimeSettings,
    /// The simulated hand of `synhand sim-hand` (`[sim]`).
    pub sim: crate::runtime::SimSettings,
    /// The ROS 2 bridge of `synhand ros2` (`[ros2]`).
    pub ros2: crate::runtime::Ros2Settings,
    /// The Zenoh bridge of `synhand bridge zenoh` (`[zenoh]`).
    pub zenoh: crate::runtime::ZenohSettings,
    /// The object a hand closes on (`[object]`), in the target hand's base frame.
    pub object: Option<crate::contact::Object>,
    /// The object's mass, friction and contact stiffness (`[object]`).
    pub object_properties: crate::grasp::ObjectProperties,
    /// How grasps are judged and squeezed (`[grasp]`).
    pub grasp: crate::grasp::GraspSettings,
    doc: Arc<ConfigText>,
    resolved: Arc<Mutex<BTreeMap<SectionKind, toml::Value>>>,
}

/// Reads `path` as an input (see [`crate::output::read_input`]); the error names the file and
/// `what` it is.
fn read_text(path: &Path, what: &str) -> Result<String, ConfigError> {
    crate::output::read_input(path).map_err(|e| ConfigError {
        file: path.to_path_buf(),
        line: None,
        column: None,
        field: None,
        message: format!("cannot read {what}: {e}"),
    })
}

impl Config {
    /// Reads and parses a config file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ConfigError> {
        let path = path.as_ref();
        let text = read_text(path, "the config")?;
        Self::parse(&text, path)
    }

    /// Replaces the config's object (shape, pose, mass, friction, stiffness) with the
    /// `[object]` section of another TOML file, checked as a config's own `[object]` is
    /// (errors name that file, the line and the field).
    pub fn replace_object(&mut self, path: impl AsRef<Path>) -> Result<(), ConfigError> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct ObjectFile {
            object: crate::contact::ObjectSettings,
        }
        let path = path.as_ref();
        let text = read_text(path, "the object file")?;
        let doc = ConfigText {
            file: path.to_path_buf(),
            text: text.clone(),
        };
        let raw: ObjectFile = toml::from_str(&text).map_err(|e| {
            let field = e.span().and_then(|sp| field_at(&text, sp.start));
            doc.error_at(
                e.span(),
                field,
                format!(
                    "{} (an object file holds one [object] section, as a config's)",
                    e.message()
                ),
            )
        })?;
        let error = |(field, message): (&'static str, String)| {
            doc.error_at(
                find_field_span(&text, "object", field),
                Some(format!("object.{field}")),
                message,
            )
        };
        self.object = Some(raw.object.object().map_err(error)?);
        self.object_properties = raw.object.properties().map_err(error)?;
        Ok(())
    }

    /// Parses config text; `file` is used for error messages and relative paths.
    pub fn parse(text: &str, file: impl AsRef<Path>) -> Result<Self, ConfigError> {
        let doc = Arc::new(ConfigText {
            file: file.as_ref().to_path_buf(),
            text: text.to_string(),
        });
        let raw: RawConfig = toml::from_str(text).map_err(|e| {
            let msg = e.message().to_string();
            let field = msg
                .strip_prefix("unknown field `")
                .and_then(|s| s.split('`').next())
                .map(|s| s.to_string())
                .or_else(|| msg.strip_prefix("missing field `").and_then(|s| s.split('`').next()).map(|s| s.to_string()));
            // A bad value: name the field from where it is (`[section]` header + key).
            let field = field.or_else(|| e.span().and_then(|sp| field_at(text, sp.start)));
            let hint = if msg.starts_with("unknown field") {
                " (a config has the sections [source], [synergy], [mapping], [target], [pipeline], [runtime], [sim], [object] and [grasp])"
            } else {
                ""
            };
            doc.error_at(e.span(), field, format!("{msg}{hint}"))
        })?;
        check_settings(
            &doc,
            &raw.pipeline,
            &raw.runtime,
            &raw.sim,
            &raw.ros2,
            &raw.zenoh,
            &raw.grasp,
        )?;
        let object_error = |(field, message): (&'static str, String)| {
            doc.error_at(
                find_field_span(text, "object", field),
                Some(format!("object.{field}")),
                message,
            )
        };
        let (object, object_properties) = match &raw.object {
            Some(o) => (
                Some(o.object().map_err(object_error)?),
                o.properties().map_err(object_error)?,
            ),
            None => (None, Default::default()),
        };
        let resolved = Arc::new(Mutex::new(BTreeMap::new()));
        let section =
            |kind: SectionKind,
             raw: Option<&toml::Spanned<BTreeMap<String, toml::Spanned<toml::Value>>>>|
             -> Result<Option<Section>, ConfigError> {
                let Some(raw) = raw else { return Ok(None) };
                let tag = kind.tag();
                let Some(v) = raw.get_ref().get(tag) else {
                    return Err(doc.error_at(
                        Some(raw.span()),
                        Some(format!("{}.{tag}", kind.key())),
                        format!(
                            "missing field `{tag}`: the [{}] section must name its plugin",
                            kind.key()
                        ),
                    ));
                };
                let Some(name) = v.get_ref().as_str() else {
                    return Err(doc.error_at(
                        Some(v.span()),
                        Some(format!("{}.{tag}", kind.key())),
                        "expected a string (a registered name)",
                    ));
                };
                Ok(Some(Section {
                    kind,
                    name: name.to_string(),
                    name_span: Some(v.span()),
                    doc: doc.clone(),
                    explicit: true,
                    resolved: resolved.clone(),
                    alias: None,
                }))
            };
        let source = section(SectionKind::Source, Some(&raw.source))?.unwrap();
        let synergy = section(SectionKind::Synergy, Some(&raw.synergy))?.unwrap();
        let mapping =
            section(SectionKind::Mapping, raw.mapping.as_ref())?.unwrap_or_else(|| Section {
                kind: SectionKind::Mapping,
                name: "identity".into(),
                name_span: None,
                doc: doc.clone(),
                explicit: false,
                resolved: resolved.clone(),
                alias: None,
            });
        let target =
            section(SectionKind::Target, raw.target.as_ref())?.unwrap_or_else(|| Section {
                kind: SectionKind::Target,
                alias: Some(SectionKind::Source),
                ..source.clone()
            });
        Ok(Self {
            source,
            synergy,
            mapping,
            target,
            pipeline: raw.pipeline,
            runtime: raw.runtime,
            sim: raw.sim,
            ros2: raw.ros2,
            zenoh: raw.zenoh,
            object,
            object_properties,
            grasp: raw.grasp,
            doc,
            resolved,
        })
    }

    /// The file the config came from.
    pub fn file(&self) -> &Path {
        &self.doc.file
    }

    /// Checks every field of `[pipeline]`, `[runtime]`, `[sim]` and `[grasp]` against its
    /// range, as [`parse`](Self::parse) does: the one check, run again after a command line
    /// changed a field (`synhand run --rate`), so that a value is valid wherever it comes from.
    pub fn check_settings(&self) -> Result<(), ConfigError> {
        check_settings(
            &self.doc,
            &self.pipeline,
            &self.runtime,
            &self.sim,
            &self.ros2,
            &self.zenoh,
            &self.grasp,
        )
    }

    /// A config error at a `[pipeline]` field.
    pub fn pipeline_error(&self, field: &str, message: impl Into<String>) -> ConfigError {
        self.field_error("pipeline", field, message)
    }

    /// A config error at a field of `[runtime]`, `[sim]` or another top-level section.
    pub fn field_error(
        &self,
        section: &str,
        field: &str,
        message: impl Into<String>,
    ) -> ConfigError {
        // `services.command` of `runtime` is the field `command` of `[runtime.services]`.
        let (table, key) = match field.rsplit_once('.') {
            Some((sub, key)) => (format!("{section}.{sub}"), key),
            None => (section.to_string(), field),
        };
        self.doc.error_at(
            find_field_span(&self.doc.text, &table, key),
            Some(format!("{section}.{field}")),
            message,
        )
    }

    /// The config with every default filled in, as TOML, once the pipeline has been built.
    pub fn resolved(&self) -> String {
        let mut t = toml::Table::new();
        let r = match self.resolved.lock() {
            Ok(r) => r.clone(),
            Err(_) => BTreeMap::new(),
        };
        for (k, v) in r.iter() {
            t.insert(k.key().to_string(), v.clone());
        }
        if let Ok(toml::Value::Table(p)) = toml::Value::try_from(&self.pipeline) {
            t.insert("pipeline".into(), toml::Value::Table(p));
        }
        if let Ok(toml::Value::Table(p)) = toml::Value::try_from(&self.runtime) {
            t.insert("runtime".into(), toml::Value::Table(p));
        }
        if let Ok(toml::Value::Table(p)) = toml::Value::try_from(&self.sim) {
            t.insert("sim".into(), toml::Value::Table(p));
        }
        toml::to_string(&t).unwrap_or_default()
    }
}

impl Section {
    /// A section with only a plugin name and no parameters, as if written
    /// `[<kind>]\n<tag> = "<name>"` in a file named `<inline>`.
    pub fn named(kind: SectionKind, name: &str) -> Self {
        Section {
            kind,
            name: name.to_string(),
            name_span: None,
            doc: Arc::new(ConfigText {
                file: PathBuf::from("<inline>"),
                text: String::new(),
            }),
            explicit: false,
            resolved: Arc::new(Mutex::new(BTreeMap::new())),
            alias: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Deserialize, serde::Serialize)]
    #[serde(deny_unknown_fields)]
    struct P {
        components: usize,
        #[serde(default)]
        dataset: Option<String>,
    }

    const GOOD: &str = "[source]\nhand = \"h\"\n\n[synergy]\nmethod = \"pca\"\ncomponents = 2\n";

    #[test]
    fn params_skip_the_tag_and_fill_resolved() {
        let c = Config::parse(GOOD, "c.toml").unwrap();
        let p: P = c.synergy.params().unwrap();
        assert_eq!(p.components, 2);
        assert_eq!(c.mapping.name, "identity");
        assert_eq!(c.target.name, "h");
        assert!(c.resolved().contains("components = 2"));
    }

    #[test]
    fn unknown_field_names_line_and_field() {
        let c = Config::parse(&format!("{GOOD}bogus = 3\n"), "c.toml").unwrap();
        let e = c.synergy.params::<P>().unwrap_err();
        assert_eq!(e.line, Some(7), "{e}");
        assert_eq!(e.field.as_deref(), Some("synergy.bogus"));
        assert!(
            e.to_string()
                .starts_with("c.toml:7:1: field `synergy.bogus`: unknown field"),
            "{e}"
        );
    }

    #[test]
    fn realtime_table_parses_and_a_bad_priority_names_its_line() {
        let c = Config::parse(
            &format!("{GOOD}[runtime.realtime]\npriority = 80\ncpu = 1\nlock_memory = true\ncpu_dma_latency_us = 0\n"),
            "c.toml",
        )
        .unwrap();
        let rt = &c.runtime.realtime;
        assert_eq!(
            (rt.priority, rt.cpu, rt.lock_memory),
            (Some(80), Some(1), true)
        );
        assert_eq!((rt.cpu_dma_latency_us, rt.required), (Some(0), false));
        assert!(!Config::parse(GOOD, "c.toml")
            .unwrap()
            .runtime
            .realtime
            .any());
        let e = Config::parse(
            &format!("{GOOD}[runtime]\nwait = \"blocking\"\n[runtime.realtime]\npriority = 0\n"),
            "c.toml",
        )
        .unwrap_err();
        assert_eq!(e.line, Some(10), "{e}");
        assert_eq!(e.field.as_deref(), Some("runtime.realtime.priority"), "{e}");
        assert!(e.to_string().contains("from 1 to 99, found 0"), "{e}");
    }

    #[test]
    fn wrong_type_names_line() {
        let c = Config::parse(
            &GOOD.replace("components = 2", "components = \"two\""),
            "c.toml",
        )
        .unwrap();
        let e = c.synergy.params::<P>().unwrap_err();
        assert_eq!(e.line, Some(6), "{e}");
        assert_eq!(e.field.as_deref(), Some("synergy.components"), "{e}");
    }

    #[test]
    fn unknown_section_and_missing_tag() {
        let e = Config::parse(&format!("{GOOD}[extra]\nx = 1\n"), "c.toml").unwrap_err();
        assert_eq!(e.line, Some(7), "{e}");
        assert!(e.to_string().contains("unknown field `extra`"), "{e}");
        let e = Config::parse(
            "[source]\nname = \"h\"\n[synergy]\nmethod = \"pca\"\n",
            "c.toml",
        )
        .unwrap_err();
        assert_eq!(e.field.as_deref(), Some("source.hand"), "{e}");
        assert_eq!(e.line, Some(1), "{e}");
    }

    #[test]
    fn line_col_counts_from_one() {
        assert_eq!(line_col("ab\ncd", 3), (2, 1));
        assert_eq!(line_col("ab\ncd", 1), (1, 2));
    }
}
