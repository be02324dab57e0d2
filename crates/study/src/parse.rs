//! Reading a study from its JSON text: the keys checked against the schema first
//! (`keys`), then serde's parse, its errors said with the field's dotted path in the
//! study file's words. The types it reads into are `spec`'s, which know nothing of this.

use crate::error::StudyError;
use crate::spec::Study;
use crate::words::cut;

/// Rewrites serde's message into ours where the structure tells more: every value under
/// `grid` is an axis, so an error there says what an axis may be. (Unknown and missing
/// keys never reach serde: `keys::check` finds them first, from the schema.)
fn explain(path: &str, message: &str) -> (String, String) {
    if path.starts_with("grid.") {
        return (
            path.to_string(),
            "must be a list of numbers, {\"from\", \"to\", \"steps\"} or {\"from\", \"to\", \"step\"}"
                .to_string(),
        );
    }
    (path.to_string(), plain(message))
}

/// serde's "invalid type: X, expected Y" in the study file's words, the value cut to
/// 60 characters (a 100,000-character value was echoed whole).
fn plain(message: &str) -> String {
    let Some(rest) =
        message.strip_prefix("invalid type: ").or_else(|| message.strip_prefix("invalid value: "))
    else {
        return cut(message, 200);
    };
    let Some((got, want)) = rest.rsplit_once(", expected ") else { return cut(message, 200) };
    let want = match want {
        "u64" | "u32" | "usize" => "a whole number, 0 or more".to_string(),
        "f64" | "f32" => "a number".to_string(),
        "a boolean" => "true or false".to_string(),
        "a sequence" => "a list".to_string(),
        "internally tagged enum Distribution" => "a distribution: an object with `dist` and its parameters \
            (uniform {min, max}, normal {mean, std}, lognormal {median, sigma_ln}, triangular {min, mode, max})"
            .to_string(),
        w if w.starts_with("struct ") => "an object of its fields (`stickslip schema` lists them)".to_string(),
        w if w.starts_with("untagged enum ") || w.starts_with("enum ") => {
            "one of the forms `stickslip schema` gives".to_string()
        }
        w => w.to_string(),
    };
    let got = if let Some(v) = got.strip_prefix("string ") {
        format!("the text {}", cut(v, 60))
    } else if let Some(v) = got.strip_prefix("floating point ").or_else(|| got.strip_prefix("integer ")) {
        format!("the number {}", v.trim_matches('`'))
    } else if let Some(v) = got.strip_prefix("boolean ") {
        v.trim_matches('`').to_string()
    } else {
        match got {
            "map" => "an object".to_string(),
            "sequence" => "a list".to_string(),
            "null" => "null".to_string(),
            g => cut(g, 60),
        }
    };
    format!("must be {want}, got {got}")
}

/// Turns serde_path_to_error's `sections[0].x` into our `sections.0.x`.
pub fn dotted(path: &str) -> String {
    path.replace("[", ".").replace("]", "").trim_start_matches('.').to_string()
}

impl Study {
    /// Parses a study from JSON text. Malformed JSON is reported with line and column;
    /// a field-level error names the field by its dotted path.
    pub fn from_json(text: &str) -> Result<Study, StudyError> {
        // Keys first, against the schema: hints that do not depend on serde's wording.
        if let Ok(value) = serde_json::from_str::<serde_json::Value>(text) {
            if !value.is_object() {
                let kind = match value {
                    serde_json::Value::Array(_) => "a list",
                    serde_json::Value::String(_) => "a string",
                    serde_json::Value::Number(_) => "a number",
                    serde_json::Value::Bool(_) => "a boolean",
                    _ => "null",
                };
                return Err(StudyError::invalid(
                    "",
                    format!("a study file holds one JSON object, got {kind}"),
                ));
            }
            crate::keys::check(&value)?;
        }
        let de = &mut serde_json::Deserializer::from_str(text);
        match serde_path_to_error::deserialize::<_, Study>(&mut *de) {
            // Nothing may follow the object: a second object or stray text is refused.
            Ok(study) => match de.end() {
                Ok(()) => Ok(study),
                Err(e) => Err(StudyError::invalid(
                    "",
                    format!(
                        "text after the study's JSON object at line {}, column {}: a study file holds one object",
                        e.line(),
                        e.column()
                    ),
                )),
            },
            Err(err) => {
                let path = dotted(&err.path().to_string());
                let inner = err.into_inner();
                if inner.is_syntax() || inner.is_eof() {
                    return Err(StudyError::Invalid {
                        path: String::new(),
                        message: format!(
                            "malformed JSON at line {}, column {}: {}",
                            inner.line(),
                            inner.column(),
                            strip_position(&inner.to_string())
                        ),
                    });
                }
                let (path, message) = explain(&path, &strip_position(&inner.to_string()));
                Err(StudyError::Invalid { path, message })
            }
        }
    }
}

/// serde_json appends " at line L column C"; we report the path instead.
fn strip_position(message: &str) -> String {
    match message.rfind(" at line ") {
        Some(i) => message[..i].to_string(),
        None => message.to_string(),
    }
}
