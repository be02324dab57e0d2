//! What identifies a study's results: a hash of its resolved form (every default filled
//! in; the output directory and the description, which change no result, left out),
//! and for a shard, which shard it is.

use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::design::Plan;
use crate::hash::fnv1a;
use crate::shard::Shard;

/// The identity of a run's results.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Identity {
    /// Hash of `study`, as 16 hex digits.
    pub hash: String,
    /// The resolved study without its output directory and description.
    pub study: Value,
    /// The shard, if the run is one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<Shard>,
    /// The engine that computed them: its version and build (`0.1.0 (v0.1-12-gabc)`),
    /// where known. Not part of the hash: finished results of another build are still
    /// this study's, but a journal is resumed and shards are merged only by the build
    /// that began them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub engine: Option<String>,
    /// The written order of the grid's axes and of the drawn parameters where it is not
    /// sorted (a JSON value sorts keys, so `study` cannot show it), `section: a, b`: hashed,
    /// and named when it is all that differs.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub order: Vec<String>,
}

impl Identity {
    /// The identity of `plan` (run whole, or as `shard`).
    pub fn of(plan: &Plan, shard: Option<Shard>) -> Identity {
        let mut study = plan.study.clone();
        study.output.dir = None;
        study.description = String::new();
        // The grid's order is part of the study (its first axis varies slowest), and so
        // is the parameters' (the design's columns and the tables' follow it, issue 28),
        // but a JSON value sorts an object's keys: an order other than sorted is hashed
        // too. (Sorted ones hash as before this was added.)
        let sections = [
            ("grid", study.grid.iter().map(|(k, _)| k).collect::<Vec<&str>>()),
            (
                "random.parameters",
                study.random.iter().flat_map(|r| r.parameters.iter().map(|(k, _)| k)).collect(),
            ),
            (
                "sensitivity.parameters",
                study.sensitivity.iter().flat_map(|s| s.parameters.iter().map(|(k, _)| k)).collect(),
            ),
            (
                "calibration.parameters",
                study.calibration.iter().flat_map(|c| c.parameters.iter().map(|(k, _)| k)).collect(),
            ),
            (
                "calibration.models",
                study.calibration.iter().flat_map(|c| c.models.iter().map(|(k, _)| k)).collect(),
            ),
        ];
        let mut listed = Vec::new();
        let mut hashed = String::new();
        for (section, order) in sections {
            let mut sorted = order.clone();
            sorted.sort_unstable();
            if order != sorted {
                listed.push(format!("{section}: {}", order.join(", ")));
                // The grid's words are those it was first hashed with.
                let name = if section == "grid" { "grid order" } else { section };
                hashed.push_str(&format!("\n{name}: {}", order.join(", ")));
            }
        }
        // A Sobol' design is randomised by its seed since issue 24 (a random digital
        // shift): results of the unshifted sequence are another study's.
        let sobol = match &study.random {
            Some(r) if r.import.is_none() && r.method() == crate::spec::Method::Sobol => {
                "\nsobol: random digital shift"
            }
            _ => "",
        };

        let study = serde_json::to_value(&study).expect("the study serialises");
        let hash = format!("{:016x}", fnv1a(format!("{study}{hashed}{sobol}").as_bytes()));
        Identity { hash, study, shard, engine: None, order: listed }
    }

    /// The identity with the engine that computes the results.
    pub fn built_by(self, engine: Option<String>) -> Identity {
        Identity { engine, ..self }
    }

    /// Whether `other` was computed by another build (both known and different).
    pub fn other_build(&self, other: &Identity) -> bool {
        matches!((&self.engine, &other.engine), (Some(a), Some(b)) if a != b)
    }

    /// Whether two identities name the same results.
    pub fn same_as(&self, other: &Identity) -> bool {
        self.hash == other.hash && self.study == other.study && self.shard == other.shard
    }

    /// What differs between `self` (found) and `other` (asked for), one line each, at
    /// most `limit` lines.
    pub fn differences(&self, other: &Identity, limit: usize) -> Vec<String> {
        let mut out = Vec::new();
        if self.shard != other.shard {
            let show = |s: &Option<Shard>| {
                s.map_or("the whole study".to_string(), |s| format!("shard {}/{}", s.index, s.count))
            };
            out.push(format!("shard: {} there, {} asked for", show(&self.shard), show(&other.shard)));
        }
        diff(&self.study, &other.study, String::new(), &mut out, limit);
        if out.is_empty() && self.hash != other.hash {
            let section = |line: &String| line.split(": ").next().unwrap_or_default().to_string();
            let mut named: Vec<String> = self.order.iter().chain(&other.order).map(section).collect();
            named.sort();
            named.dedup();
            for s in &named {
                let find = |o: &[String]| {
                    o.iter()
                        .find(|l| &section(l) == s)
                        .map_or("sorted".to_string(), |l| l[s.len() + 2..].to_string())
                };
                if find(&self.order) != find(&other.order) {
                    out.push(format!(
                        "{s}: the same in another order ({} there, {} in this study)",
                        find(&self.order),
                        find(&other.order)
                    ));
                }
            }
            if out.is_empty() {
                out.push("grid: the same axes in another order (the first varies slowest)".to_string());
            }
        }
        out.truncate(limit);
        out
    }
}

fn diff(a: &Value, b: &Value, path: String, out: &mut Vec<String>, limit: usize) {
    if out.len() >= limit || a == b {
        return;
    }
    let at = |k: &str| if path.is_empty() { k.to_string() } else { format!("{path}.{k}") };
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            for (k, va) in x {
                diff(va, y.get(k).unwrap_or(&Value::Null), at(k), out, limit);
            }
            for (k, vb) in y {
                if !x.contains_key(k) {
                    diff(&Value::Null, vb, at(k), out, limit);
                }
            }
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
            for (i, (va, vb)) in x.iter().zip(y).enumerate() {
                diff(va, vb, at(&i.to_string()), out, limit);
            }
        }
        _ => out
            .push(format!("{}: {a} there, {b} in this study", if path.is_empty() { "study" } else { &path })),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::Study;

    fn identity(text: &str) -> Identity {
        Identity::of(&Plan::new(Study::from_json(text).unwrap()).unwrap(), None)
    }

    #[test]
    fn the_hash_ignores_the_output_directory_and_sees_everything_else() {
        let a = identity(r#"{"name": "x", "output": {"dir": "a"}}"#);
        let b = identity(r#"{"name": "x", "output": {"dir": "b"}}"#);
        let c = identity(r#"{"name": "x", "simulation": {"duration_s": 30}}"#);
        assert!(a.same_as(&b));
        assert!(!a.same_as(&c));
        assert_eq!(a.differences(&c, 5), vec!["simulation.duration_s: null there, 30.0 in this study"]);
    }

    #[test]
    fn shards_parse_and_partition() {
        let s = Shard::parse("1/3").unwrap();
        assert_eq!(s, Shard { index: 1, count: 3 });
        assert!(s.holds(4) && !s.holds(3));
        for bad in ["3/3", "1", "a/2", "0/0"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
        assert_eq!(fnv1a(b"a"), 0xaf63dc4c8601ec8c);
    }
}
