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
use crate::words::nearest;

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

/// The kind of value a varied field takes: what a sample's number stands for in it.
#[derive(Clone, Debug, PartialEq)]
pub enum Kind {
    /// A real number (`bit.friction`).
    Number,
    /// A whole number, 0 or more (`simulation.elements`, `wob.lobes`).
    Integer,
    /// A boolean (`axial.enabled`), given as 0 (false) or 1 (true).
    Boolean,
    /// A choice field (`bit.law`): its names as the grid lists them (`stribeck`, `rgd`);
    /// its values are their indices, 0, 1, ...
    Choice(Vec<String>),
}

/// What a number stands for in its field ([`Param::setting`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Setting<'a> {
    /// A real number.
    Number(f64),
    /// A whole number.
    Integer(u64),
    /// A boolean.
    Boolean(bool),
    /// The name of a choice.
    Choice(&'a str),
}

/// Why a number does not stand for a value of its field ([`Param::setting`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Misfit {
    /// A real field's value is not finite.
    NotFinite,
    /// An integer field's value is not a whole number, 0 or more.
    NotWhole,
    /// A boolean field's value is neither 0 nor 1.
    NotBoolean,
    /// A choice field's value is no index of its choices.
    NoChoice,
}

/// A varied field's values as a table's column holds them ([`Param::column_values`]).
#[derive(Clone, Debug, PartialEq)]
pub enum ColumnValues {
    /// A real field's numbers.
    Numbers(Vec<f64>),
    /// An integer field's whole numbers.
    Integers(Vec<i64>),
    /// A boolean field's booleans.
    Booleans(Vec<bool>),
    /// A choice field's names (none for a value that is no index of them).
    Names(Vec<Option<String>>),
}

/// A checked parameter path.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    /// The path as written (`bit.friction`).
    pub path: String,
    root: Root,
    keys: Vec<Key>,
    kind: Kind,
}

impl Param {
    /// The kind of value the field takes.
    pub fn kind(&self) -> &Kind {
        &self.kind
    }

    /// Whether the field takes any real number (not an integer, a boolean or a choice):
    /// what a distribution or a bisection may vary.
    pub fn is_continuous(&self) -> bool {
        self.kind == Kind::Number
    }

    /// Whether the field is a boolean, given as 0 or 1.
    pub fn is_boolean(&self) -> bool {
        self.kind == Kind::Boolean
    }

    /// Whether the field is a choice (its values are indices into [`Param::choices`]).
    pub fn is_choice(&self) -> bool {
        matches!(self.kind, Kind::Choice(_))
    }

    /// A choice field's names (empty for any other field).
    pub fn choices(&self) -> &[String] {
        match &self.kind {
            Kind::Choice(names) => names,
            _ => &[],
        }
    }

    /// The name of a choice field's value `x` (an index), if it is one.
    pub fn choice(&self, x: f64) -> Option<&str> {
        (x >= 0.0 && x.fract() == 0.0).then(|| self.choices().get(x as usize).map(String::as_str)).flatten()
    }

    /// What `x` stands for in the field, or why it stands for nothing: the one decoding
    /// of a varied value, which setting a sample's model and checking a grid or an
    /// imported table ask.
    pub(crate) fn setting(&self, x: f64) -> Result<Setting<'_>, Misfit> {
        match &self.kind {
            Kind::Choice(_) => self.choice(x).map(Setting::Choice).ok_or(Misfit::NoChoice),
            Kind::Boolean if x == 0.0 || x == 1.0 => Ok(Setting::Boolean(x == 1.0)),
            Kind::Boolean => Err(Misfit::NotBoolean),
            Kind::Integer if x.fract() == 0.0 && x >= 0.0 && x.is_finite() => Ok(Setting::Integer(x as u64)),
            Kind::Integer => Err(Misfit::NotWhole),
            Kind::Number if x.is_finite() => Ok(Setting::Number(x)),
            Kind::Number => Err(Misfit::NotFinite),
        }
    }

    /// The field's `values` as its column in a table holds them: a choice's names, a
    /// boolean's truth (1 is true), an integer's whole number, a real number as it is.
    pub(crate) fn column_values(&self, values: Vec<f64>) -> ColumnValues {
        match &self.kind {
            Kind::Choice(_) => {
                ColumnValues::Names(values.iter().map(|&v| self.choice(v).map(str::to_string)).collect())
            }
            Kind::Boolean => ColumnValues::Booleans(values.iter().map(|&v| v == 1.0).collect()),
            Kind::Integer => ColumnValues::Integers(values.iter().map(|&v| v as i64).collect()),
            Kind::Number => ColumnValues::Numbers(values),
        }
    }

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
        self.try_set(root, keys, value).is_ok()
    }

    /// Checks `path` as a choice field that takes each of `names` (an enum such as
    /// `bit.law` or `top_drive.tuning`, or an optional one such as `axial.top`) and returns
    /// it as a parameter whose values are the indices of `names`.
    pub fn resolve_choice(&self, path: &str, context: &str, names: &[String]) -> Result<Param, StudyError> {
        let at = format!("{context}.{path}");
        let (root, keys, node) = self.locate(path, &at)?;
        if node.is_number() || node.is_boolean() || node.is_object() || node.is_array() {
            return Err(StudyError::invalid(
                at,
                format!("`{path}` is {}, not a choice field: give numbers", type_name(node)),
            ));
        }
        if names.is_empty() {
            return Err(StudyError::invalid(at, "an empty list: give at least one name"));
        }
        for (i, name) in names.iter().enumerate() {
            if names[..i].contains(name) {
                return Err(StudyError::invalid(at, format!("`{name}` is listed twice")));
            }
            if let Err(e) = self.try_set(root, &keys, Value::String(name.clone())) {
                return Err(StudyError::invalid(at, format!("`{name}` is not a value of `{path}`: {e}")));
            }
        }
        Ok(Param { path: path.to_string(), root, keys, kind: Kind::Choice(names.to_vec()) })
    }

    /// The model or simulation with `value` at `keys`, or why it does not deserialise.
    fn try_set(&self, root: Root, keys: &[Key], value: Value) -> Result<(), String> {
        let mut tree = self.root(root).clone();
        *leaf_mut(&mut tree, keys).ok_or("no such field")? = value;
        let result = match root {
            Root::Model => serde_json::from_value::<Model>(tree).map(|_| ()),
            Root::Simulation => serde_json::from_value::<Simulation>(tree).map(|_| ()),
        };
        result.map_err(|e| e.to_string())
    }

    /// Checks `path` and returns it as a parameter. `context` is where the path was
    /// written (`grid` or `random.parameters`), for the error's path.
    pub fn resolve(&self, path: &str, context: &str) -> Result<Param, StudyError> {
        let at = format!("{context}.{path}");
        let (root, keys, node) = self.locate(path, &at)?;
        if node.is_boolean() {
            return Ok(Param { path: path.to_string(), root, keys, kind: Kind::Boolean });
        }
        if !self.accepts(root, &keys, Value::from(1u64)) {
            // A string, or a null that takes no number (an optional choice, `axial.top`).
            let hint = if node.is_string() || node.is_null() {
                if context == "grid" {
                    " (a choice field: a grid varies it by name, `[\"a\", \"b\"]`)"
                } else {
                    " (a choice field: only a grid can vary it, by name)"
                }
            } else {
                ""
            };
            return Err(StudyError::invalid(
                at,
                format!("`{path}` is not a numeric field (it is {}){hint}", type_name(node)),
            ));
        }
        let kind = if self.accepts(root, &keys, Value::from(0.5)) { Kind::Number } else { Kind::Integer };
        Ok(Param { path: path.to_string(), root, keys, kind })
    }

    /// The root, keys and current value of `path`, or an error at `at` naming the
    /// nearest known path.
    fn locate(&self, path: &str, at: &str) -> Result<(Root, Vec<Key>, &Value), StudyError> {
        let at = at.to_string();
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
        Ok((root, keys, node))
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
            let json = match param.setting(x) {
                Ok(Setting::Number(v)) => Value::from(v),
                Ok(Setting::Integer(n)) => Value::from(n),
                Ok(Setting::Boolean(b)) => Value::Bool(b),
                Ok(Setting::Choice(name)) => Value::String(name.to_string()),
                Err(misfit) => {
                    let why = match misfit {
                        Misfit::NoChoice => format!("no choice has index {x}"),
                        Misfit::NotBoolean => format!("a boolean takes 0 (false) or 1 (true), got {x}"),
                        Misfit::NotWhole => format!("must be a whole number >= 0, got {x}"),
                        Misfit::NotFinite => format!("drew a non-finite value {x}"),
                    };
                    return Err(format!("{}: {why}", param.path));
                }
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
        assert!(f.is_continuous() && l.is_continuous() && e.kind() == &Kind::Integer && km.is_continuous());
        let (m, s) = b.instantiate([(&f, 0.3), (&l, 2000.0), (&e, 8.0), (&km, 1e9)]).unwrap();
        assert_eq!(m.bit.friction, 0.3);
        assert_eq!(m.sections[0].length_m, 2000.0);
        assert_eq!(s.elements, stickslip_dynamics::Elements::Count(8));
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
        assert!(error("bit.law").contains("not a numeric field (it is a string) (a choice field"));
        let on = base().resolve("axial.enabled", "grid").unwrap();
        assert!(on.is_boolean() && on.setting(1.0) == Ok(Setting::Boolean(true)));
        assert!(!base().instantiate([(&on, 0.0)]).unwrap().0.axial.enabled);
        assert!(base().instantiate([(&on, 0.5)]).unwrap_err().contains("0 (false) or 1 (true)"));
        assert!(error("bit").contains("not a numeric field (it is an object)"));
        assert!(error("sections.3.length_m").contains("not an index below 1"));
        assert_eq!(base().resolve("wob.lobes", "grid").unwrap().setting(2.5), Err(Misfit::NotWhole));
    }

    #[test]
    fn choice_fields_resolve_by_name_and_set_by_index() {
        let b = base();
        let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let law = b.resolve_choice("bit.law", "grid", &names(&["stribeck", "rgd"])).unwrap();
        let top = b.resolve_choice("axial.top", "grid", &names(&["feed", "wob"])).unwrap();
        assert!(law.is_choice() && law.choice(1.0) == Some("rgd") && law.choice(2.0).is_none());
        let (m, _) = b.instantiate([(&law, 1.0), (&top, 0.0)]).unwrap();
        assert_eq!(m.bit.law, stickslip_dynamics::BitLaw::Rgd);
        assert_eq!(m.axial.top, Some(stickslip_dynamics::AxialTop::Feed));
        let bad = b.resolve_choice("bit.law", "grid", &names(&["stribeck", "rdg"])).unwrap_err().to_string();
        assert!(bad.contains("`rdg` is not a value of `bit.law`") && bad.contains("rgd"), "{bad}");
        let twice = b.resolve_choice("bit.law", "grid", &names(&["rgd", "rgd"])).unwrap_err().to_string();
        assert!(twice.contains("listed twice"), "{twice}");
        let numeric = b.resolve_choice("bit.friction", "grid", &names(&["x"])).unwrap_err().to_string();
        assert!(numeric.contains("not a choice field"), "{numeric}");
    }
}
