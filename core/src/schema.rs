//! The JSON Schema of a config (`synhand schema`), composed from the serde types themselves:
//! the settings sections from core's types, and each `[source]`, `[synergy]`, `[mapping]` and
//! `[target]` as one choice per registered plugin, tagged by its `hand` or `method` and holding
//! the parameters that plugin reads (each plugin describes its own with
//! [`Registry::describe_params`](crate::Registry::describe_params)).
//!
//! A TOML config is validated against it as the JSON its tables read as (`toml` to
//! `serde_json::Value`). Editors with a TOML language server (Taplo, Even Better TOML) complete
//! and check configs from it: `#:schema ./synhand.schema.json` at the top of a file.
//!
//! The schema checks the shape (names, types, required fields, unknown keys); the ranges and the
//! cross-field checks (a joint that exists on the hand, a posture of the right length) are
//! `synhand check`'s.

use serde_json::{json, Map, Value};
use std::collections::BTreeMap;

/// A schema for `T`, as JSON, with its definitions under `$defs`.
pub fn of<T: schemars::JsonSchema>() -> Value {
    serde_json::to_value(schemars::schema_for!(T)).unwrap_or(Value::Bool(true))
}

/// Moves a schema's `$defs` into `defs` and returns the schema without them.
fn lift_defs(mut s: Value, defs: &mut Map<String, Value>) -> Value {
    if let Some(o) = s.as_object_mut() {
        o.remove("$schema");
        o.remove("title");
        if let Some(Value::Object(d)) = o.remove("$defs") {
            for (k, v) in d {
                defs.entry(k).or_insert(v);
            }
        }
    }
    s
}

/// One plugin's section: its parameters with the tag (`hand = "name"`) required and fixed.
fn tagged(
    tag: &str,
    name: &str,
    description: &str,
    params: Option<&Value>,
    defs: &mut Map<String, Value>,
) -> Value {
    let mut s = match params {
        Some(p) => lift_defs(p.clone(), defs),
        // A plugin that did not describe its parameters: any table.
        None => json!({"type": "object"}),
    };
    let o = s.as_object_mut().expect("an object schema");
    o.insert("type".into(), json!("object"));
    let props = o
        .entry("properties")
        .or_insert_with(|| json!({}))
        .as_object_mut()
        .expect("properties");
    props.insert(
        tag.into(),
        json!({"const": name, "description": description}),
    );
    let req = o.entry("required").or_insert_with(|| json!([]));
    if let Some(r) = req.as_array_mut() {
        r.push(json!(tag));
    }
    s
}

/// The whole config's schema. `plugins` lists, per section kind, each plugin's name,
/// description and parameter schema.
pub(crate) fn config(
    hands: Vec<(String, String, Option<Value>)>,
    methods: Vec<(String, String, Option<Value>)>,
    mappings: Vec<(String, String, Option<Value>)>,
) -> Value {
    let mut defs = Map::new();
    let choice =
        |tag: &str, list: &[(String, String, Option<Value>)], defs: &mut Map<String, Value>| {
            let one: Vec<Value> = list
                .iter()
                .map(|(n, d, p)| tagged(tag, n, d, p.as_ref(), defs))
                .collect();
            json!({
                "description": format!("one of {} plugins, named by `{tag}`", list.len()),
                "type": "object",
                "required": [tag],
                "properties": {tag: {"enum": list.iter().map(|x| x.0.clone()).collect::<Vec<_>>()}},
                "oneOf": one,
            })
        };
    let source = choice("hand", &hands, &mut defs);
    let synergy = choice("method", &methods, &mut defs);
    let mapping = choice("method", &mappings, &mut defs);
    let target = source.clone();
    let mut sections: BTreeMap<&str, Value> = BTreeMap::new();
    sections.insert("source", source);
    sections.insert("synergy", synergy);
    sections.insert("mapping", mapping);
    sections.insert("target", target);
    sections.insert(
        "pipeline",
        lift_defs(of::<crate::config::PipelineSettings>(), &mut defs),
    );
    sections.insert(
        "runtime",
        lift_defs(of::<crate::runtime::RuntimeSettings>(), &mut defs),
    );
    sections.insert(
        "sim",
        lift_defs(of::<crate::runtime::SimSettings>(), &mut defs),
    );
    sections.insert(
        "ros2",
        lift_defs(of::<crate::runtime::Ros2Settings>(), &mut defs),
    );
    sections.insert(
        "zenoh",
        lift_defs(of::<crate::runtime::ZenohSettings>(), &mut defs),
    );
    sections.insert(
        "object",
        lift_defs(of::<crate::contact::ObjectSettings>(), &mut defs),
    );
    sections.insert(
        "grasp",
        lift_defs(of::<crate::grasp::GraspSettings>(), &mut defs),
    );
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": "https://synhand.invalid/schema/config.json",
        "title": "synhand config",
        "description": "A synhand config: [source] and [synergy] required; [mapping] defaults to identity, [target] to the source hand. Generated by `synhand schema` from the registered plugins.",
        "type": "object",
        "required": ["source", "synergy"],
        "additionalProperties": false,
        "properties": sections,
        "$defs": defs,
    })
}

/// The parameters of a plugin that reads none: an empty table (for
/// [`Registry::describe_params`](crate::Registry::describe_params)).
#[derive(serde::Deserialize, serde::Serialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct NoParams {}
