//! Overrides from the command line (`--set PATH=VALUE`, docs/study.md section 4): a
//! value set into the study file's JSON before it is read, so that it meets the same
//! checks and messages as the file, and becomes part of the study (its identity, its
//! study.json). PATH is a dotted path of the file (`simulation.elements`,
//! `grid.table.speed_rpm`, `random.parameters.bit.friction`, `sections.0.length_m`), or
//! of the model without its `model.` (`bit.friction`). Where the schema has a map keyed
//! by parameter path (`grid`, `random.parameters`, ...), the rest of PATH is its key.

use serde::de::{MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use serde_json::Value;

use crate::error::StudyError;
use crate::words::nearest;

/// A JSON tree whose objects keep the order their keys were written in (a grid's axes
/// vary in that order; serde_json's `Value` sorts them).
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Tree {
    Null,
    Bool(bool),
    Number(serde_json::Number),
    String(String),
    Array(Vec<Tree>),
    Object(Vec<(String, Tree)>),
}

impl Tree {
    fn from_value(v: &Value) -> Tree {
        match v {
            Value::Null => Tree::Null,
            Value::Bool(b) => Tree::Bool(*b),
            Value::Number(n) => Tree::Number(n.clone()),
            Value::String(s) => Tree::String(s.clone()),
            Value::Array(a) => Tree::Array(a.iter().map(Tree::from_value).collect()),
            Value::Object(o) => {
                Tree::Object(o.iter().map(|(k, v)| (k.clone(), Tree::from_value(v))).collect())
            }
        }
    }

    /// The entry `key` of an object, made if missing.
    fn entry<'a>(entries: &'a mut Vec<(String, Tree)>, key: &str, or: Tree) -> &'a mut Tree {
        let i = match entries.iter().position(|(k, _)| k == key) {
            Some(i) => i,
            None => {
                entries.push((key.to_string(), or));
                entries.len() - 1
            }
        };
        &mut entries[i].1
    }

    fn set(entries: &mut Vec<(String, Tree)>, key: &str, value: Tree) {
        *Tree::entry(entries, key, Tree::Null) = value;
    }
}

impl<'de> Deserialize<'de> for Tree {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Tree, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Tree;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("JSON")
            }
            fn visit_unit<E>(self) -> Result<Tree, E> {
                Ok(Tree::Null)
            }
            fn visit_bool<E>(self, b: bool) -> Result<Tree, E> {
                Ok(Tree::Bool(b))
            }
            fn visit_i64<E>(self, n: i64) -> Result<Tree, E> {
                Ok(Tree::Number(n.into()))
            }
            fn visit_u64<E>(self, n: u64) -> Result<Tree, E> {
                Ok(Tree::Number(n.into()))
            }
            fn visit_f64<E>(self, x: f64) -> Result<Tree, E> {
                Ok(serde_json::Number::from_f64(x).map_or(Tree::Null, Tree::Number))
            }
            fn visit_str<E>(self, s: &str) -> Result<Tree, E> {
                Ok(Tree::String(s.to_string()))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Tree, A::Error> {
                let mut items = Vec::new();
                while let Some(item) = seq.next_element()? {
                    items.push(item);
                }
                Ok(Tree::Array(items))
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Tree, A::Error> {
                let mut entries = Vec::new();
                while let Some((k, v)) = map.next_entry::<String, Tree>()? {
                    entries.push((k, v));
                }
                Ok(Tree::Object(entries))
            }
        }
        deserializer.deserialize_any(V)
    }
}

impl Serialize for Tree {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            Tree::Null => serializer.serialize_unit(),
            Tree::Bool(b) => serializer.serialize_bool(*b),
            Tree::Number(n) => n.serialize(serializer),
            Tree::String(s) => serializer.serialize_str(s),
            Tree::Array(a) => serializer.collect_seq(a),
            Tree::Object(o) => serializer.collect_map(o.iter().map(|(k, v)| (k, v))),
        }
    }
}

/// `text` (a study file) with `overrides` set into it, as JSON text; the file's own
/// error (its line and column) when it is not JSON.
pub(crate) fn applied(text: &str, overrides: &[Override]) -> Result<String, StudyError> {
    let Ok(mut tree) = serde_json::from_str::<Tree>(text) else {
        return crate::spec::Study::from_json(text).map(|_| text.to_string());
    };
    // A results directory's study.json (as `results` knows it): its study is what is
    // overridden.
    let is_results =
        serde_json::from_str::<Value>(text).is_ok_and(|v| crate::results::study_in_results(&v).is_some());
    if is_results && let Tree::Object(entries) = &tree {
        tree = entries.iter().find(|(k, _)| k == "study").expect("a results file has its study").1.clone();
    }
    for o in overrides {
        apply(&mut tree, o)?;
    }
    Ok(serde_json::to_string(&tree).expect("a tree serialises"))
}

/// One `--set PATH=VALUE`.
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    /// The path as given.
    pub path: String,
    /// The value: JSON, or a bare word taken as a string (`bit.law=stribeck`).
    pub value: Value,
}

impl Override {
    /// Parses `PATH=VALUE`.
    pub fn parse(text: &str) -> Result<Override, StudyError> {
        let Some((path, value)) = text.split_once('=') else {
            return Err(StudyError::invalid(
                "--set",
                format!("`{}` is not PATH=VALUE (for example bit.friction=0.4)", crate::words::cut(text, 60)),
            ));
        };
        let path = path.trim();
        if path.is_empty() || path.split('.').any(str::is_empty) {
            return Err(StudyError::invalid("--set", format!("`{path}` is not a dotted path")));
        }
        let value = serde_json::from_str(value.trim()).unwrap_or_else(|_| Value::String(value.to_string()));
        Ok(Override { path: path.to_string(), value })
    }
}

/// The schema node that `node` stands for: its `$ref` followed, an `Option`'s `T`.
fn resolve<'a>(mut node: &'a Value, root: &'a Value) -> &'a Value {
    loop {
        if let Some(name) = node.get("$ref").and_then(Value::as_str) {
            match root.get("$defs").and_then(|d| d.get(name.trim_start_matches("#/$defs/"))) {
                Some(target) => node = target,
                None => return node,
            }
        } else if let Some(branches) = node.get("anyOf").and_then(Value::as_array) {
            let non_null: Vec<&Value> =
                branches.iter().filter(|b| b.get("type") != Some(&"null".into())).collect();
            match non_null.as_slice() {
                [one] if one.get("$ref").is_some() => node = one,
                _ => return node,
            }
        } else {
            return node;
        }
    }
}

/// Sets `o` into `study` (a study file's JSON object).
pub(crate) fn apply(study: &mut Tree, o: &Override) -> Result<(), StudyError> {
    let root = crate::schema();
    let at = format!("--set {}", o.path);
    let value = Tree::from_value(&o.value);
    let mut keys: Vec<&str> = o.path.split('.').collect();
    let top = resolve(&root, &root);
    let properties = top.get("properties").and_then(Value::as_object).expect("the study has fields");
    if !properties.contains_key(keys[0]) {
        // The model's own fields stand for themselves: bit.friction is model.bit.friction.
        let model = resolve(&properties["model"], &root);
        let fields = model.get("properties").and_then(Value::as_object).expect("the model has fields");
        if !fields.contains_key(keys[0]) {
            let names = properties.keys().chain(fields.keys()).map(String::as_str);
            let hint = nearest(keys[0], names).map_or(String::new(), |n| format!("; did you mean `{n}`?"));
            return Err(StudyError::invalid(
                at,
                format!("`{}` is neither a field of the study file nor of the model{hint}", keys[0]),
            ));
        }
        keys.insert(0, "model");
    }
    let mut schema = top;
    let mut node = study;
    let mut k = 0;
    while k < keys.len() {
        schema = resolve(schema, &root);
        let last = k + 1 == keys.len();
        if let Some(fields) = schema.get("properties").and_then(Value::as_object) {
            let key = keys[k];
            let entries = as_object(node, &at)?;
            if last {
                Tree::set(entries, key, value);
                return Ok(());
            }
            // An unknown field is left to the file's check, which names the nearest.
            schema = fields.get(key).unwrap_or(&Value::Null);
            node = Tree::entry(entries, key, Tree::Null);
            k += 1;
        } else if schema.get("additionalProperties").is_some_and(Value::is_object) {
            // A map keyed by parameter path: the rest of the path is the key.
            let key = keys[k..].join(".");
            Tree::set(as_object(node, &at)?, &key, value);
            return Ok(());
        } else if schema.get("items").is_some() {
            if !matches!(node, Tree::Array(_)) {
                // A list the file leaves to its default: index into the default.
                *node = schema.get("default").map_or(Tree::Array(Vec::new()), Tree::from_value);
            }
            let Tree::Array(items) = node else {
                return Err(StudyError::invalid(at, "no list to index here"));
            };
            let Ok(i) = keys[k].parse::<usize>() else {
                return Err(StudyError::invalid(at, format!("`{}` indexes a list: give a number", keys[k])));
            };
            if i >= items.len() {
                return Err(StudyError::invalid(
                    at,
                    format!("the list has {} entries: there is no entry {i}", items.len()),
                ));
            }
            if last {
                items[i] = value;
                return Ok(());
            }
            node = &mut items[i];
            schema = schema.get("items").expect("checked");
            k += 1;
        } else {
            // A leaf (a number, a choice): the path goes no deeper.
            return Err(StudyError::invalid(
                at,
                format!("`{}` is a value, not a section: it has no field `{}`", keys[..k].join("."), keys[k]),
            ));
        }
    }
    Ok(())
}

fn as_object<'a>(node: &'a mut Tree, at: &str) -> Result<&'a mut Vec<(String, Tree)>, StudyError> {
    if *node == Tree::Null {
        *node = Tree::Object(Vec::new());
    }
    match node {
        Tree::Object(entries) => Ok(entries),
        _ => Err(StudyError::invalid(at, "sets a field inside a value that is not an object")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(study: &str, overrides: &[&str]) -> Result<Value, String> {
        let overrides: Vec<Override> = overrides
            .iter()
            .map(|o| Override::parse(o))
            .collect::<Result<_, _>>()
            .map_err(|e| e.to_string())?;
        let text = applied(study, &overrides).map_err(|e| e.to_string())?;
        Ok(serde_json::from_str(&text).unwrap())
    }

    /// The grid keeps the order its axes were written in (its first axis varies
    /// slowest), whatever is set.
    #[test]
    fn the_order_of_the_file_is_kept() {
        let text = applied(
            r#"{"name": "x", "grid": {"wob.amplitude_n": [0], "table.speed_rpm": [40]}}"#,
            &[Override::parse("grid.bit.friction=[0.4]").unwrap()],
        )
        .unwrap();
        assert_eq!(
            text,
            r#"{"name":"x","grid":{"wob.amplitude_n":[0],"table.speed_rpm":[40],"bit.friction":[0.4]}}"#
        );
    }

    #[test]
    fn paths_of_the_file_and_of_the_model_are_set() {
        let v = set(
            r#"{"name": "x", "grid": {"table.speed_rpm": [40]}}"#,
            &[
                "bit.friction=0.4",
                "simulation.elements=12",
                "grid.table.speed_rpm=[50, 60]",
                "bit.law=stribeck",
                "random.parameters.bit.static_torque_nm={\"dist\": \"uniform\", \"min\": 1, \"max\": 2}",
            ],
        )
        .unwrap();
        assert_eq!(v["model"]["bit"]["friction"], 0.4);
        assert_eq!(v["model"]["bit"]["law"], "stribeck");
        assert_eq!(v["simulation"]["elements"], 12);
        assert_eq!(v["grid"]["table.speed_rpm"], serde_json::json!([50, 60]));
        assert_eq!(v["random"]["parameters"]["bit.static_torque_nm"]["max"], 2);
    }

    #[test]
    fn a_section_is_indexed_from_the_default_list() {
        let v = set(r#"{"name": "x"}"#, &["sections.0.length_m=2500"]).unwrap();
        assert_eq!(v["model"]["sections"][0]["length_m"], 2500);
        assert_eq!(v["model"]["sections"][0]["outer_diameter_m"], 0.1397, "the default's other fields stay");
        let e = set(r#"{"name": "x"}"#, &["sections.3.length_m=2500"]).unwrap_err();
        assert!(e.contains("there is no entry 3"), "{e}");
    }

    #[test]
    fn bad_overrides_say_what_is_wrong() {
        let e = set(r#"{"name": "x"}"#, &["bit.friction"]).unwrap_err();
        assert!(e.contains("is not PATH=VALUE"), "{e}");
        let e = set(r#"{"name": "x"}"#, &["bitt.friction=1"]).unwrap_err();
        assert!(e.contains("did you mean `bit`"), "{e}");
        let e = set(r#"{"name": "x"}"#, &["bit.friction.x=1"]).unwrap_err();
        assert!(e.contains("is a value, not a section"), "{e}");
    }
}
