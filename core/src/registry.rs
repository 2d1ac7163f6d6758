//! The plugin registry: names used in config files, mapped to factories.
//!
//! Plugins register themselves the way bevy's do:
//!
//! ```ignore
//! let mut registry = Registry::new();
//! registry.add_plugin(&UrdfHandsPlugin).add_plugin(&PcaPlugin);
//! ```

use crate::config::Section;
use crate::error::{ConfigError, Error};
use crate::hand::HandKinematics;
use crate::mapping::MappingStrategy;
use crate::synergy::SynergySource;
use crate::table::AngleUnit;
use std::collections::BTreeMap;
use std::sync::Arc;

/// What a hand factory gets.
pub struct HandContext<'a> {
    pub section: &'a Section,
    pub registry: &'a Registry,
}

/// What a synergy-source factory gets: its section and the hand the synergies live on.
pub struct SynergyContext<'a> {
    pub section: &'a Section,
    pub hand: &'a Arc<dyn HandKinematics>,
    pub registry: &'a Registry,
}

/// What a mapping factory gets: its section, both hands and the synergy source's dimensions.
pub struct MappingContext<'a> {
    pub section: &'a Section,
    pub source_hand: &'a Arc<dyn HandKinematics>,
    pub target_hand: &'a Arc<dyn HandKinematics>,
    /// `(posture_dim, synergy_dim)` of the configured source.
    pub synergy_dims: (usize, usize),
    pub registry: &'a Registry,
}

pub type HandFactory =
    Box<dyn Fn(&HandContext<'_>) -> Result<Arc<dyn HandKinematics>, Error> + Send + Sync>;
pub type SynergyFactory =
    Box<dyn Fn(&SynergyContext<'_>) -> Result<Box<dyn SynergySource>, Error> + Send + Sync>;
pub type MappingFactory =
    Box<dyn Fn(&MappingContext<'_>) -> Result<Box<dyn MappingStrategy>, Error> + Send + Sync>;

/// A registered plugin: a one-line description and its factory.
pub struct Entry<F> {
    pub description: String,
    pub factory: F,
}

/// A posture table shipped with a plugin, usable in config as `dataset = "<name>"`.
#[derive(Debug, Clone)]
pub struct Dataset {
    pub name: String,
    pub description: String,
    /// The hand the postures were recorded on.
    pub hand: String,
    pub unit: AngleUnit,
    /// The CSV text.
    pub csv: &'static str,
    /// Where the file lives in the repository (for messages).
    pub origin: &'static str,
    /// The registered name that builds [`hand`](Self::hand) with default parameters, where
    /// the table is a library of named grasps for every human-like hand: grasp libraries then
    /// carry it by joint role ([`crate::roles`]) onto source hands that have no table of their
    /// own. `None`: the table serves its own hand only.
    pub carry_from: Option<&'static str>,
}

/// Grasps a synergy method names in its own input space: a grasp-parameter source's taxonomy
/// (the muscle model's 33 Feix grasps). Grasp programs look names up here for that method, so
/// `tripod` means one grasp wherever it can be expressed.
#[derive(Debug, Clone)]
pub struct NamedGrasps {
    /// The synergy method (`[synergy] method`).
    pub method: String,
    /// Where the names come from, for messages (`the Feix taxonomy`).
    pub origin: String,
    /// Name → the method's inputs.
    pub grasps: Vec<(String, Vec<f64>)>,
}

/// The form grasp names are compared in: lower case, spaces and hyphens as underscores
/// (`Large Diameter`, `large-diameter` and `large_diameter` are one name).
pub fn grasp_key(name: &str) -> String {
    name.trim().to_lowercase().replace([' ', '-'], "_")
}

/// A set of registrations.
pub trait Plugin {
    /// Adds this plugin's hands, synergy sources, mappings and datasets.
    fn build(&self, registry: &mut Registry);
}

/// Hands, synergy sources, mappings and datasets by name.
#[derive(Default)]
pub struct Registry {
    hands: BTreeMap<String, Entry<HandFactory>>,
    synergies: BTreeMap<String, Entry<SynergyFactory>>,
    mappings: BTreeMap<String, Entry<MappingFactory>>,
    datasets: BTreeMap<String, Dataset>,
    named_grasps: BTreeMap<String, NamedGrasps>,
    duplicates: Vec<String>,
    /// The JSON Schema of each plugin's parameters, by (section kind, name).
    params: BTreeMap<(&'static str, String), serde_json::Value>,
}

/// The registered name nearest to `name`, if any is close.
pub fn nearest<'a>(name: &str, known: impl IntoIterator<Item = &'a String>) -> Option<&'a String> {
    known
        .into_iter()
        .map(|k| {
            (
                strsim::damerau_levenshtein(&name.to_lowercase(), &k.to_lowercase()),
                k,
            )
        })
        .filter(|(d, k)| *d <= 3.max(k.len() / 3))
        .min_by_key(|(d, _)| *d)
        .map(|(_, k)| k)
}

fn unknown(section: &Section, what: &str, known: Vec<&String>) -> ConfigError {
    let list = known
        .iter()
        .map(|s| s.as_str())
        .collect::<Vec<_>>()
        .join(", ");
    let hint = match nearest(&section.name, known.iter().copied()) {
        Some(n) => format!(" Did you mean `{n}`?"),
        None => String::new(),
    };
    section.name_error(format!(
        "unknown {what} `{}`. Registered: {list}.{hint}",
        section.name
    ))
}

impl Registry {
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a plugin's registrations.
    pub fn add_plugin(&mut self, plugin: &dyn Plugin) -> &mut Self {
        plugin.build(self);
        self
    }

    /// Registers a hand under `name`. A second registration of a name is ignored and reported by
    /// [`duplicates`](Self::duplicates).
    pub fn register_hand(
        &mut self,
        name: &str,
        description: &str,
        factory: HandFactory,
    ) -> &mut Self {
        if self.hands.contains_key(name) {
            self.duplicates.push(format!("hand `{name}`"));
        } else {
            self.hands.insert(
                name.into(),
                Entry {
                    description: description.into(),
                    factory,
                },
            );
        }
        self
    }

    /// Registers a synergy source under `name`.
    pub fn register_synergy(
        &mut self,
        name: &str,
        description: &str,
        factory: SynergyFactory,
    ) -> &mut Self {
        if self.synergies.contains_key(name) {
            self.duplicates.push(format!("synergy method `{name}`"));
        } else {
            self.synergies.insert(
                name.into(),
                Entry {
                    description: description.into(),
                    factory,
                },
            );
        }
        self
    }

    /// Registers a mapping strategy under `name`.
    pub fn register_mapping(
        &mut self,
        name: &str,
        description: &str,
        factory: MappingFactory,
    ) -> &mut Self {
        if self.mappings.contains_key(name) {
            self.duplicates.push(format!("mapping `{name}`"));
        } else {
            self.mappings.insert(
                name.into(),
                Entry {
                    description: description.into(),
                    factory,
                },
            );
        }
        self
    }

    /// Registers a shipped posture table.
    pub fn register_dataset(&mut self, dataset: Dataset) -> &mut Self {
        if self.datasets.contains_key(&dataset.name) {
            self.duplicates.push(format!("dataset `{}`", dataset.name));
        } else {
            self.datasets.insert(dataset.name.clone(), dataset);
        }
        self
    }

    /// Registers the grasps a method names in its input space.
    pub fn register_named_grasps(&mut self, grasps: NamedGrasps) -> &mut Self {
        if self.named_grasps.contains_key(&grasps.method) {
            self.duplicates
                .push(format!("named grasps of method `{}`", grasps.method));
        } else {
            self.named_grasps.insert(grasps.method.clone(), grasps);
        }
        self
    }

    /// The grasps `method` names, if it registered any.
    pub fn named_grasps(&self, method: &str) -> Option<&NamedGrasps> {
        self.named_grasps.get(method)
    }

    /// Every method's named grasps.
    pub fn all_named_grasps(&self) -> impl Iterator<Item = &NamedGrasps> {
        self.named_grasps.values()
    }

    /// Names registered twice (the second registration was ignored).
    pub fn duplicates(&self) -> &[String] {
        &self.duplicates
    }

    /// Describes the parameters the plugin `name` of `kind` reads (its `params::<T>()` type),
    /// for the config's JSON Schema ([`config_schema`](Self::config_schema)).
    pub fn describe_params<T: schemars::JsonSchema>(
        &mut self,
        kind: crate::SectionKind,
        name: &str,
    ) -> &mut Self {
        let k = match kind {
            crate::SectionKind::Source | crate::SectionKind::Target => "hand",
            crate::SectionKind::Synergy => "synergy",
            crate::SectionKind::Mapping => "mapping",
        };
        self.params
            .insert((k, name.to_string()), crate::schema::of::<T>());
        self
    }

    /// The JSON Schema of a config with these plugins ([`crate::schema`]).
    pub fn config_schema(&self) -> serde_json::Value {
        let list = |k: &'static str, names: Vec<(&String, &str)>| {
            names
                .into_iter()
                .map(|(n, d)| {
                    (
                        n.clone(),
                        d.to_string(),
                        self.params.get(&(k, n.clone())).cloned(),
                    )
                })
                .collect::<Vec<_>>()
        };
        crate::schema::config(
            list("hand", self.hands().collect()),
            list("synergy", self.synergies().collect()),
            list("mapping", self.mappings().collect()),
        )
    }

    pub fn hands(&self) -> impl Iterator<Item = (&String, &str)> {
        self.hands.iter().map(|(k, v)| (k, v.description.as_str()))
    }
    pub fn synergies(&self) -> impl Iterator<Item = (&String, &str)> {
        self.synergies
            .iter()
            .map(|(k, v)| (k, v.description.as_str()))
    }
    pub fn mappings(&self) -> impl Iterator<Item = (&String, &str)> {
        self.mappings
            .iter()
            .map(|(k, v)| (k, v.description.as_str()))
    }
    pub fn datasets(&self) -> impl Iterator<Item = &Dataset> {
        self.datasets.values()
    }
    pub fn dataset(&self, name: &str) -> Option<&Dataset> {
        self.datasets.get(name)
    }

    /// Builds the hand a `[source]` or `[target]` section names.
    pub fn build_hand(&self, section: &Section) -> Result<Arc<dyn HandKinematics>, Error> {
        let e = self
            .hands
            .get(&section.name)
            .ok_or_else(|| unknown(section, "hand", self.hands.keys().collect()))?;
        let built = (e.factory)(&HandContext {
            section,
            registry: self,
        })
        .map_err(|e| section.locate(e))?;
        section.refuse_unread_params()?;
        Ok(built)
    }

    /// Builds the synergy source a `[synergy]` section names, on `hand`.
    pub fn build_synergy(
        &self,
        section: &Section,
        hand: &Arc<dyn HandKinematics>,
    ) -> Result<Box<dyn SynergySource>, Error> {
        let e = self
            .synergies
            .get(&section.name)
            .ok_or_else(|| unknown(section, "synergy method", self.synergies.keys().collect()))?;
        let built = (e.factory)(&SynergyContext {
            section,
            hand,
            registry: self,
        })
        .map_err(|e| section.locate(e))?;
        section.refuse_unread_params()?;
        Ok(built)
    }

    /// Builds the mapping a `[mapping]` section names.
    pub fn build_mapping(
        &self,
        section: &Section,
        source_hand: &Arc<dyn HandKinematics>,
        target_hand: &Arc<dyn HandKinematics>,
        synergy_dims: (usize, usize),
    ) -> Result<Box<dyn MappingStrategy>, Error> {
        let e = self
            .mappings
            .get(&section.name)
            .ok_or_else(|| unknown(section, "mapping", self.mappings.keys().collect()))?;
        let built = (e.factory)(&MappingContext {
            section,
            source_hand,
            target_hand,
            synergy_dims,
            registry: self,
        })
        .map_err(|e| section.locate(e))?;
        section.refuse_unread_params()?;
        Ok(built)
    }
}
