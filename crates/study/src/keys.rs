//! The keys of a study file checked against the JSON Schema that its types generate
//! (`stickslip schema`), before serde reads it: an unknown key gets the nearest valid
//! name and the list of allowed ones, a missing key is named, an unknown value of a
//! named choice (a bit law, a distribution) lists the choices. The hints come from the
//! structure of the schema, not from the wording of serde's messages.

use serde_json::Value;

use crate::error::StudyError;
use crate::words::nearest;

/// Walks `value` along `schema` (whose `$defs` are in `root`), at `path`.
fn walk(value: &Value, schema: &Value, root: &Value, path: &str) -> Result<(), StudyError> {
    let at = |key: &str| if path.is_empty() { key.to_string() } else { format!("{path}.{key}") };
    if let Some(reference) = schema.get("$ref").and_then(Value::as_str) {
        let name = reference.trim_start_matches("#/$defs/");
        return match root.get("$defs").and_then(|d| d.get(name)) {
            Some(target) => walk(value, target, root, path),
            None => Ok(()),
        };
    }
    // `Option<T>`: T or null. Other unions (a grid axis) are left to serde.
    if let Some(branches) = schema.get("anyOf").and_then(Value::as_array) {
        let non_null: Vec<&Value> =
            branches.iter().filter(|b| b.get("type") != Some(&"null".into())).collect();
        if let ([one], false) = (non_null.as_slice(), value.is_null()) {
            return walk(value, one, root, path);
        }
        return Ok(());
    }
    // A named choice: unit variants (strings) or variants tagged by a key (`dist`).
    if let Some(branches) = schema.get("oneOf").and_then(Value::as_array) {
        return choice(value, branches, root, path);
    }
    if let (Some(choices), Some(given)) = (schema.get("enum").and_then(Value::as_array), value.as_str()) {
        let names: Vec<&str> = choices.iter().filter_map(Value::as_str).collect();
        return known(given, &names, path, "value");
    }
    let Some(object) = value.as_object() else {
        if let (Some(items), Some(array)) = (schema.get("items"), value.as_array()) {
            for (i, item) in array.iter().enumerate() {
                walk(item, items, root, &at(&i.to_string()))?;
            }
        }
        return Ok(());
    };
    if let Some(properties) = schema.get("properties").and_then(Value::as_object) {
        let names: Vec<&str> = properties.keys().map(String::as_str).collect();
        for (key, item) in object {
            match properties.get(key) {
                Some(property) => walk(item, property, root, &at(key))?,
                None if schema.get("additionalProperties") == Some(&Value::Bool(false)) => {
                    known(key, &names, &at(key), "field")?;
                }
                None => {}
            }
        }
        for required in schema.get("required").and_then(Value::as_array).into_iter().flatten() {
            if let Some(name) = required.as_str()
                && !object.contains_key(name)
            {
                let why = if name == "seed" {
                    format!(
                        "required when `{}` is present (a study is reproducible or it is nothing)",
                        if path.is_empty() { "random" } else { path }
                    )
                } else {
                    "required field is missing".to_string()
                };
                return Err(StudyError::invalid(at(name), why));
            }
        }
        // A drawn design needs its seed; an imported one draws nothing.
        if path == "random" && !object.contains_key("seed") && !object.contains_key("import") {
            return Err(StudyError::invalid(
                at("seed"),
                "required when `random` is present (a study is reproducible or it is nothing)",
            ));
        }
    } else if let Some(values) = schema.get("additionalProperties").filter(|v| v.is_object()) {
        // A map keyed by parameter path.
        for (key, item) in object {
            walk(item, values, root, &at(key))?;
        }
    }
    Ok(())
}

/// `given` must be one of `names`; otherwise the error names the nearest.
fn known(given: &str, names: &[&str], path: &str, kind: &str) -> Result<(), StudyError> {
    if names.contains(&given) {
        return Ok(());
    }
    let hint =
        nearest(given, names.iter().copied()).map_or(String::new(), |n| format!("; did you mean `{n}`?"));
    let allowed = names.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", ");
    let given = crate::words::cut(given, 60);
    Err(StudyError::invalid(
        crate::words::cut(path, 200),
        format!("unknown {kind} `{given}`{hint} (allowed: {allowed})"),
    ))
}

/// A value of a `oneOf`: a string among the branches' constants, or an object whose tag
/// (the property every branch fixes with `const`) picks its branch.
fn choice(value: &Value, branches: &[Value], root: &Value, path: &str) -> Result<(), StudyError> {
    let constant = |b: &Value| b.get("const").or_else(|| b.get("enum").and_then(|e| e.get(0))).cloned();
    if let Some(given) = value.as_str() {
        let names: Vec<String> = branches
            .iter()
            .filter_map(|b| constant(b).and_then(|c| c.as_str().map(str::to_string)))
            .collect();
        if names.len() == branches.len() {
            let names: Vec<&str> = names.iter().map(String::as_str).collect();
            return known(given, &names, path, "value");
        }
        return Ok(());
    }
    let Some(object) = value.as_object() else { return Ok(()) };
    // The tag: a property that is a constant in the first branch.
    let Some(first) = branches.first().and_then(|b| b.get("properties")).and_then(Value::as_object) else {
        return Ok(());
    };
    let Some((tag, _)) = first.iter().find(|(_, p)| p.get("const").is_some()) else { return Ok(()) };
    let tagged = |b: &Value| b.get("properties").and_then(|p| p.get(tag)).and_then(constant);
    let names: Vec<String> =
        branches.iter().filter_map(|b| tagged(b).and_then(|c| c.as_str().map(str::to_string))).collect();
    let at = if path.is_empty() { tag.clone() } else { format!("{path}.{tag}") };
    let Some(given) = object.get(tag).and_then(Value::as_str) else {
        return Err(StudyError::invalid(at, "required field is missing"));
    };
    let branch = branches.iter().find(|b| tagged(b).as_ref().and_then(Value::as_str) == Some(given));
    match branch {
        Some(b) => walk(value, b, root, path),
        None => {
            let names: Vec<&str> = names.iter().map(String::as_str).collect();
            known(given, &names, &at, "value")
        }
    }
}

/// Checks the keys of the study file `value` against the study's schema (generated once
/// per process: it is the same for every file).
pub fn check(value: &Value) -> Result<(), StudyError> {
    static SCHEMA: std::sync::OnceLock<Value> = std::sync::OnceLock::new();
    let schema = SCHEMA.get_or_init(crate::schema);
    walk(value, schema, schema, "")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn error(text: &str) -> String {
        check(&serde_json::from_str(text).unwrap()).unwrap_err().to_string()
    }

    #[test]
    fn unknown_keys_and_values_are_named_with_the_nearest() {
        let e = error(r#"{"name": "x", "model": {"bit": {"frction": 0.4}}}"#);
        assert!(
            e.starts_with("model.bit.frction: unknown field `frction`; did you mean `friction`? (allowed: "),
            "{e}"
        );
        let e = error(r#"{"name": "x", "model": {"bit": {"law": "stribek"}}}"#);
        assert!(e.starts_with("model.bit.law: unknown value `stribek`; did you mean `stribeck`?"), "{e}");
        let e = error(
            r#"{"name": "x", "random": {"samples": 2, "seed": 1, "parameters": {"bit.friction": {"dist": "gauss"}}}}"#,
        );
        assert!(e.starts_with("random.parameters.bit.friction.dist: unknown value `gauss`"), "{e}");
        let e = error(r#"{"name": "x", "sections": []}"#);
        assert!(e.starts_with("sections: unknown field `sections`"), "{e}");
        let e = error(r#"{"name": "x", "model": {"sections": [{}, {"lenght_m": 3}]}}"#);
        assert!(e.starts_with("model.sections.1.lenght_m: unknown field"), "{e}");
        let e = error(
            r#"{"name": "x", "random": {"samples": 2, "seed": 1, "parameters": {"bit.friction": {"dist": "normal", "mean": 1, "std": 1, "sigma": 2}}}}"#,
        );
        assert!(e.starts_with("random.parameters.bit.friction.sigma: unknown field `sigma`"), "{e}");
    }

    #[test]
    fn missing_keys_are_named() {
        assert_eq!(error(r#"{"model": {}}"#), "name: required field is missing");
        let e = error(r#"{"name": "x", "sensitivity": {"samples": 2, "metrics": [], "parameters": {}}}"#);
        assert_eq!(
            e,
            "sensitivity.seed: required when `sensitivity` is present (a study is reproducible or it is nothing)"
        );
        let e = error(r#"{"name": "x", "random": {"samples": 2, "parameters": {}}}"#);
        assert!(e.starts_with("random.seed: required when `random` is present"), "{e}");
    }

    /// Issue 28: a 100,000-character bad name or value was echoed whole.
    #[test]
    fn long_bad_names_and_values_are_cut() {
        let long = "y".repeat(100_000);
        for text in [
            format!(r#"{{"name": "x", "model": {{"bit": {{"law": "{long}"}}}}}}"#),
            format!(r#"{{"name": "x", "model": {{"bit": {{"{long}": 1}}}}}}"#),
        ] {
            let e = error(&text);
            assert!(e.len() < 600 && e.contains("characters more"), "{}", &e[..200]);
        }
    }

    #[test]
    fn a_valid_study_passes() {
        for text in [
            r#"{"name": "x"}"#,
            r#"{"$schema": "s.json", "name": "x", "grid": {"table.speed_rpm": {"from": 30, "to": 60, "steps": 4}, "axial.enabled": [0, 1]},
                "random": {"samples": 4, "seed": 1, "method": "sobol", "parameters": {"bit.friction": {"dist": "lognormal", "median": 0.5, "sigma_ln": 0.1}}},
                "model": {"bit": {"law": "stribeck", "contact_stiffness": null}, "sections": [{"length_m": 100}]}}"#,
        ] {
            check(&serde_json::from_str(text).unwrap()).unwrap();
        }
    }
}
