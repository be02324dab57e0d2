//! Parameter paths: `bit.friction`, `sections.0.length_m`, `simulation.dt_s`, checked
//! against the real fields of the model and simulation types.
//!
//! The base model and simulation are held as JSON trees; a parameter is a path to a
//! leaf. Whether a leaf is numeric, and whether it is an integer, is asked of the types
//! themselves by trial deserialisation, so the checks cannot drift from the structs.
//! A boolean field (`axial.enabled`) is a parameter too, with the values 0 and 1, so
//! that a grid can switch a feature on and off; it cannot be drawn at random.

use serde_json::Value;
use stickslip_dynamics::{Model, Simulation};

use crate::error::StudyError;
use crate::spec::nearest;

/// Which tree a parameter lives in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Root {
    Model,
    Simulation,
}

#[derive(Clone, Debug, PartialEq)]
enum Key {
    Field(String),
    Index(usize),
}

/// A checked parameter path.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    /// The path as written (`bit.friction`).
    pub path: String,
    root: Root,
    keys: Vec<Key>,
    /// Whether the field is an integer (`simulation.elements`, `wob.lobes`) or a
    /// boolean (0 or 1).
    pub integer: bool,
    /// Whether the field is a boolean (`axial.enabled`), given as 0 or 1.
    pub boolean: bool,
}

impl Param {
    /// Whether `other` names the same field, however it is spelled (`sections.0.x` and
    /// `sections.00.x` are one field).
    pub fn same_field(&self, other: &Param) -> bool {
        self.root == other.root && self.keys == other.keys
    }
}

/// The base model and simulation as JSON trees, into which samples set their values.
#[derive(Clone, Debug)]
pub struct Base {
    model: Value,
    simulation: Value,
}

fn leaf_mut<'a>(mut node: &'a mut Value, keys: &[Key]) -> Option<&'a mut Value> {
    for key in keys {
        node = match key {
            Key::Field(name) => node.as_object_mut()?.get_mut(name)?,
            Key::Index(i) => node.as_array_mut()?.get_mut(*i)?,
        };
    }
    Some(node)
}

fn type_name(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "a list",
        Value::Object(_) => "an object",
    }
}

/// Every numeric leaf path below `node`, for suggestions.
fn leaf_paths(node: &Value, prefix: &str, out: &mut Vec<String>) {
    match node {
        Value::Object(map) => {
            for (k, v) in map {
                let p = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                leaf_paths(v, &p, out);
            }
        }
        Value::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                leaf_paths(v, &format!("{prefix}.{i}"), out);
            }
        }
        Value::Number(_) | Value::Null => out.push(prefix.to_string()),
        _ => {}
    }
}

impl Base {
    /// The base of a study.
    pub fn new(model: &Model, simulation: &Simulation) -> Base {
        Base {
            model: serde_json::to_value(model).expect("the model serialises"),
            simulation: serde_json::to_value(simulation).expect("the simulation serialises"),
        }
    }

    fn root(&self, root: Root) -> &Value {
        match root {
            Root::Model => &self.model,
            Root::Simulation => &self.simulation,
        }
    }

    fn accepts(&self, root: Root, keys: &[Key], value: Value) -> bool {
        let mut tree = self.root(root).clone();
        match leaf_mut(&mut tree, keys) {
            Some(leaf) => *leaf = value,
            None => return false,
        }
        match root {
            Root::Model => serde_json::from_value::<Model>(tree).is_ok(),
            Root::Simulation => serde_json::from_value::<Simulation>(tree).is_ok(),
        }
    }

    /// Checks `path` and returns it as a parameter. `context` is where the path was
    /// written (`grid` or `random.parameters`), for the error's path.
    pub fn resolve(&self, path: &str, context: &str) -> Result<Param, StudyError> {
        let at = format!("{context}.{path}");
        let (root, rest) = match path.strip_prefix("simulation.") {
            Some(rest) => (Root::Simulation, rest),
            None => (Root::Model, path),
        };
        let unknown = || {
            let mut known = Vec::new();
            leaf_paths(&self.model, "", &mut known);
            let mut sim = Vec::new();
            leaf_paths(&self.simulation, "simulation", &mut sim);
            known.extend(sim);
            let hint = nearest(path, known.iter().map(String::as_str))
                .map(|p| format!("; did you mean `{p}`?"))
                .unwrap_or_default();
            StudyError::invalid(
                at.clone(),
                format!(
                    "unknown parameter path `{path}`{hint} (a dotted path into the model or into `simulation`)"
                ),
            )
        };
        let mut node = self.root(root);
        let mut keys = Vec::new();
        for segment in rest.split('.') {
            node = match node {
                Value::Object(map) => match map.get(segment) {
                    Some(child) => {
                        keys.push(Key::Field(segment.to_string()));
                        child
                    }
                    None => return Err(unknown()),
                },
                Value::Array(items) => match segment.parse::<usize>() {
                    Ok(i) if i < items.len() => {
                        keys.push(Key::Index(i));
                        &items[i]
                    }
                    _ => {
                        return Err(StudyError::invalid(
                            at,
                            format!("`{segment}` is not an index below {} in `{path}`", items.len()),
                        ));
                    }
                },
                _ => return Err(unknown()),
            };
        }
        if node.is_boolean() {
            return Ok(Param { path: path.to_string(), root, keys, integer: true, boolean: true });
        }
        if !self.accepts(root, &keys, Value::from(1u64)) {
            return Err(StudyError::invalid(
                at,
                format!("`{path}` is not a numeric field (it is {})", type_name(node)),
            ));
        }
        let integer = !self.accepts(root, &keys, Value::from(0.5));
        Ok(Param { path: path.to_string(), root, keys, integer, boolean: false })
    }

    /// The model and simulation with `values` set at their parameters. Fails with a
    /// message when a value does not fit its field (a non-integer for an integer field,
    /// a non-finite number).
    pub fn instantiate<'a>(
        &self,
        values: impl IntoIterator<Item = (&'a Param, f64)>,
    ) -> Result<(Model, Simulation), String> {
        let (mut model, mut simulation) = (self.model.clone(), self.simulation.clone());
        for (param, x) in values {
            let json = if param.boolean {
                if x != 0.0 && x != 1.0 {
                    return Err(format!("{}: a boolean takes 0 (false) or 1 (true), got {x}", param.path));
                }
                Value::Bool(x == 1.0)
            } else if param.integer {
                if x.fract() != 0.0 || x < 0.0 || !x.is_finite() {
                    return Err(format!("{}: must be a whole number >= 0, got {x}", param.path));
                }
                Value::from(x as u64)
            } else {
                if !x.is_finite() {
                    return Err(format!("{}: drew a non-finite value {x}", param.path));
                }
                Value::from(x)
            };
            let tree = match param.root {
                Root::Model => &mut model,
                Root::Simulation => &mut simulation,
            };
            *leaf_mut(tree, &param.keys).expect("a resolved path exists") = json;
        }
        let model = serde_json::from_value(model).map_err(|e| e.to_string())?;
        let simulation = serde_json::from_value(simulation).map_err(|e| e.to_string())?;
        Ok((model, simulation))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> Base {
        Base::new(&Model::default(), &Simulation::default())
    }

    fn error(path: &str) -> String {
        base().resolve(path, "grid").unwrap_err().to_string()
    }

    #[test]
    fn numeric_paths_resolve_and_set() {
        let b = base();
        let f = b.resolve("bit.friction", "grid").unwrap();
        let l = b.resolve("sections.0.length_m", "grid").unwrap();
        let e = b.resolve("simulation.elements", "grid").unwrap();
        let km = b.resolve("bit.contact_stiffness", "grid").unwrap();
        assert!(!f.integer && !l.integer && e.integer && !km.integer);
        let (m, s) = b.instantiate([(&f, 0.3), (&l, 2000.0), (&e, 8.0), (&km, 1e9)]).unwrap();
        assert_eq!(m.bit.friction, 0.3);
        assert_eq!(m.sections[0].length_m, 2000.0);
        assert_eq!(s.elements, 8);
        assert_eq!(m.bit.contact_stiffness, Some(1e9));
        assert!(b.instantiate([(&e, 8.5)]).unwrap_err().contains("whole number"));
    }

    #[test]
    fn bad_paths_are_named_with_a_suggestion() {
        let e = error("bit.frction");
        assert!(
            e.starts_with("grid.bit.frction: unknown parameter path") && e.contains("`bit.friction`"),
            "{e}"
        );
        assert!(error("bit.law").contains("not a numeric field (it is a string)"));
        let on = base().resolve("axial.enabled", "grid").unwrap();
        assert!(on.boolean && on.integer);
        assert!(!base().instantiate([(&on, 0.0)]).unwrap().0.axial.enabled);
        assert!(base().instantiate([(&on, 0.5)]).unwrap_err().contains("0 (false) or 1 (true)"));
        assert!(error("bit").contains("not a numeric field (it is an object)"));
        assert!(error("sections.3.length_m").contains("not an index below 1"));
        assert!(base().resolve("wob.lobes", "grid").unwrap().integer);
    }
}
