//! The study file (docs/study.md section 1): serde types, parsing with field-named errors.

use std::borrow::Cow;
use std::fmt;

use schemars::{JsonSchema, Schema, SchemaGenerator, json_schema};
use serde::de::{MapAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use stickslip_dynamics::{Model, Simulation};

/// A map that keeps the order its keys were written in (grid axes vary in that order).
#[derive(Clone, Debug, PartialEq)]
pub struct OrderedMap<V>(pub Vec<(String, V)>);

impl<V> Default for OrderedMap<V> {
    fn default() -> Self {
        OrderedMap(Vec::new())
    }
}

impl<V> OrderedMap<V> {
    /// Entries in file order.
    pub fn iter(&self) -> impl Iterator<Item = (&str, &V)> {
        self.0.iter().map(|(k, v)| (k.as_str(), v))
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// Whether there are no entries.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

impl<'de, V: Deserialize<'de>> Deserialize<'de> for OrderedMap<V> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Entries<V>(std::marker::PhantomData<V>);
        impl<'de, V: Deserialize<'de>> Visitor<'de> for Entries<V> {
            type Value = OrderedMap<V>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an object keyed by parameter path")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
                let mut entries: Vec<(String, V)> = Vec::new();
                while let Some(key) = map.next_key::<String>()? {
                    if entries.iter().any(|(k, _)| *k == key) {
                        return Err(serde::de::Error::custom(format!("`{key}` is given twice")));
                    }
                    let value = map.next_value()?;
                    entries.push((key, value));
                }
                Ok(OrderedMap(entries))
            }
        }
        deserializer.deserialize_map(Entries(std::marker::PhantomData))
    }
}

impl<V: Serialize> Serialize for OrderedMap<V> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_map(self.0.iter().map(|(k, v)| (k, v)))
    }
}

impl<V: JsonSchema> JsonSchema for OrderedMap<V> {
    fn schema_name() -> Cow<'static, str> {
        format!("Map_of_{}", V::schema_name()).into()
    }
    fn json_schema(generator: &mut SchemaGenerator) -> Schema {
        json_schema!({
            "type": "object",
            "description": "Keyed by dotted parameter path (`table.speed_rpm`, `sections.0.length_m`, `simulation.dt_s`), in the order written.",
            "additionalProperties": generator.subschema_for::<V>(),
        })
    }
}

/// A study: a base model, the simulation settings, what to vary, and what to write.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Study {
    /// The JSON Schema that an editor checks this file against, for example
    /// `"../docs/study.schema.json"` (`stickslip schema` prints it). stickslip ignores it.
    #[serde(rename = "$schema", default, skip_serializing)]
    pub schema: Option<String>,
    /// Name of the study; the default output directory is `results/<name>/`.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Partial overrides of the default model (the paper's Table 1).
    #[serde(default)]
    pub model: Model,
    /// Duration, time step, metrics window and elements.
    #[serde(default)]
    pub simulation: Simulation,
    /// Full-factorial grid: parameter path -> axis; the first axis varies slowest.
    #[serde(default)]
    pub grid: OrderedMap<Axis>,
    /// A random design crossed with every grid point.
    #[serde(default)]
    pub random: Option<Random>,
    /// A Saltelli design for Sobol' sensitivity indices, crossed with every grid point
    /// (instead of `random`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensitivity: Option<Sensitivity>,
    /// Find where the regime changes along one axis, for every grid point and
    /// replicate, by a scan and bisection (instead of a grid over that axis).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub boundary: Option<Boundary>,
    /// Numerical error bars: chosen samples rerun at successive refinements of the mesh
    /// (and of the time step, if asked), written to convergence.parquet.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub convergence: Option<Convergence>,
    /// Bayesian calibration on a log (docs/study.md, "Calibration on a log"): ABC-SMC with model
    /// selection, instead of a grid, a random design, a sensitivity or a boundary.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<Calibration>,
    /// Where and what to write.
    #[serde(default)]
    pub output: Output,
}

/// One grid axis: a list of values, `{from, to, steps}` (inclusive, evenly spaced),
/// `{from, to, step}`, or a list of the names of a choice field.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(untagged)]
pub enum Axis {
    /// The values, in order.
    List(Vec<f64>),
    /// `steps` values evenly spaced from `from` to `to` inclusive.
    Steps(StepsAxis),
    /// `from`, `from + step`, ... up to `to` (included when reached within 1e-9 step).
    Step(StepAxis),
    /// The names of a choice field (`bit.law`: `["stribeck", "rgd"]`), in order.
    Choices(Vec<String>),
}

/// `{from, to, steps}`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StepsAxis {
    /// First value.
    pub from: f64,
    /// Last value.
    pub to: f64,
    /// Number of values (1 gives `from` alone).
    pub steps: u64,
}

/// `{from, to, step}`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StepAxis {
    /// First value.
    pub from: f64,
    /// Bound of the last value.
    pub to: f64,
    /// Increment; its sign must lead from `from` towards `to`.
    pub step: f64,
}

/// The random design: drawn (`samples`, `seed`, `method`, `parameters`, and optionally
/// `correlation`), or imported (`import`, in place of all of those but the seed).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Random {
    /// Number of points of the design (replicates per grid point). Required unless the
    /// design is imported.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub samples: Option<u64>,
    /// Seed of every random stream of the study. Required for a drawn design: a study is
    /// reproducible or it is nothing.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// `monte_carlo` (default), `latin_hypercube` or `sobol` (samples a power of two).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub method: Option<Method>,
    /// Parameter path -> distribution. Required unless the design is imported.
    #[serde(default, skip_serializing_if = "OrderedMap::is_empty")]
    pub parameters: OrderedMap<Distribution>,
    /// Spearman rank correlations between drawn parameters, as
    /// `[parameter, parameter, correlation]` triples, imposed by a Gaussian copula (a
    /// Latin hypercube keeps its strata: Iman-Conover). Pairs not named are independent.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub correlation: Vec<(String, String, f64)>,
    /// Your own design: the path, relative to the study file, of a CSV or Parquet file
    /// with one column per parameter path and one row per replicate; or the table itself
    /// (`{"columns": [...], "rows": [[...], ...]}`), which is how a run records it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub import: Option<Import>,
    /// A finished calibration's results directory (relative to the study file): the
    /// replicates are `samples` draws, with the seed, from its posterior's weighted
    /// particles, each with its model. Read into `import` when the study is loaded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub posterior: Option<String>,
}

impl Random {
    /// The design method (Monte Carlo when not given).
    pub fn method(&self) -> Method {
        self.method.unwrap_or_default()
    }
}

/// An imported design: a file not yet read, or its values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(untagged)]
pub enum Import {
    /// The path of a CSV or Parquet file, relative to the study file.
    File(String),
    /// The values, one row per replicate.
    Table(ImportedTable),
}

/// The values of an imported design.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ImportedTable {
    /// The file the values were read from, as the study file gave it (none for a table
    /// written into the study).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    /// Parameter paths, one per column.
    pub columns: Vec<String>,
    /// The values, one row per replicate, one value per column.
    pub rows: Vec<Vec<f64>>,
    /// The columns that are choice fields (`bit.law`), with their names: such a
    /// column's values are indices into them (a design drawn from a calibration's
    /// posterior carries each draw's model so).
    #[serde(default, skip_serializing_if = "OrderedMap::is_empty")]
    pub choices: OrderedMap<Vec<String>>,
}

/// A Bayesian calibration of the model on a log (docs/study.md, "Calibration on a log").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    /// The log: the path, relative to the study file, of a CSV or Parquet file with
    /// `t_s` and one or more of the engine's series columns (`surface_torque_nm`,
    /// `bit_speed_rpm`, `bit_torque_nm`, `wob_n`, `drive_speed_rpm`,
    /// `drive_torque_nm`); or the table itself, which is how a run records it.
    pub data: Import,
    /// The columns of the log compared with the simulation.
    pub observed: Vec<String>,
    /// Measurement noise (a standard deviation, in the column's unit) per observed
    /// column: added to the simulated column before its statistics are taken.
    #[serde(default, skip_serializing_if = "OrderedMap::is_empty")]
    pub noise: OrderedMap<f64>,
    /// Parameter path -> prior distribution.
    pub parameters: OrderedMap<Distribution>,
    /// Choice field -> its alternatives (`{"bit.law": ["threshold", "stribeck"]}`,
    /// equally likely), or alternative -> prior probability
    /// (`{"bit.law": {"threshold": 0.7, "stribeck": 0.3}}`). Every combination is a model.
    #[serde(default, skip_serializing_if = "OrderedMap::is_empty")]
    pub models: OrderedMap<Alternatives>,
    /// Particles of each generation (at least 10).
    pub particles: u64,
    /// Seed of every draw of the calibration. Required.
    pub seed: u64,
    /// Most generations (the first, from the prior, included). Default 8.
    #[serde(default = "default_generations")]
    pub generations: u32,
    /// Stop once a generation's tolerance is at or below this distance. Default none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tolerance: Option<f64>,
    /// The next tolerance is this weighted quantile of the last generation's
    /// distances, in (0, 1). Default 0.5.
    #[serde(default = "default_quantile")]
    pub quantile: f64,
    /// Stop after a generation that accepted fewer than this share of its runs.
    /// Default 0.02.
    #[serde(default = "default_min_acceptance")]
    pub min_acceptance: f64,
    /// Most simulations in all; a generation cut short by it is not used. Default 20000.
    #[serde(default = "default_max_runs")]
    pub max_runs: u64,
    /// Probability that a particle keeps its model when perturbed, in (0, 1]. Default 0.7.
    #[serde(default = "default_model_stay")]
    pub model_stay: f64,
    /// Posterior draws simulated for the posterior predictive check. Default 20.
    #[serde(default = "default_predictive")]
    pub predictive: u64,
}

/// The alternatives of a choice field in `calibration.models`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(untagged)]
pub enum Alternatives {
    /// Names, equally likely.
    Names(Vec<String>),
    /// Name -> prior probability (they need not sum to 1: they are normalised).
    Weighted(OrderedMap<f64>),
}

impl Alternatives {
    /// The names and their prior probabilities, unnormalised.
    pub fn names(&self) -> Vec<(String, f64)> {
        match self {
            Alternatives::Names(names) => names.iter().map(|n| (n.clone(), 1.0)).collect(),
            Alternatives::Weighted(map) => map.iter().map(|(n, p)| (n.to_string(), *p)).collect(),
        }
    }
}

fn default_generations() -> u32 {
    8
}

fn default_quantile() -> f64 {
    0.5
}

fn default_min_acceptance() -> f64 {
    0.02
}

fn default_max_runs() -> u64 {
    20_000
}

fn default_model_stay() -> f64 {
    0.7
}

fn default_predictive() -> u64 {
    20
}

/// Sobol' sensitivity indices by Saltelli's design (docs/study.md section 1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Sensitivity {
    /// N, the rows of each base matrix A and B (a power of two): the design has
    /// N (d + 2) runs per grid point for d parameters.
    pub samples: u64,
    /// Seed of the design's random shift and of the bootstrap. Required.
    pub seed: u64,
    /// Bootstrap resamples of the N base rows for the intervals. Default 1000.
    #[serde(default = "default_bootstrap")]
    pub bootstrap: u64,
    /// Confidence of the intervals, in (0, 1). Default 0.95.
    #[serde(default = "default_confidence")]
    pub confidence: f64,
    /// Metrics to analyse: columns of runs.parquet, or `stick_slip` (the 0/1 indicator
    /// of the regime).
    pub metrics: Vec<String>,
    /// Parameter path -> distribution (1 to 10 parameters).
    pub parameters: OrderedMap<Distribution>,
    /// Not allowed: Sobol' indices assume independent inputs (a correlated design
    /// belongs in `random.correlation`). Present only to say so.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub correlation: Vec<(String, String, f64)>,
}

/// Numerical error bars (docs/study.md section 1): the first `samples` replicates of
/// every grid point are rerun at `levels` refinements, each doubling the elements (and
/// halving the time step when `dt` is true), and the metrics' observed order, Richardson
/// estimate, the study's own run's estimated error and Roache's grid convergence index
/// go to convergence.parquet.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Convergence {
    /// Replicates per grid point to rerun (the first ones). Default 1.
    #[serde(default = "one")]
    pub samples: u64,
    /// Refinements beyond the study's own discretisation (2: three levels, what an
    /// observed order and the grid convergence index need). Default 2, at most 4.
    #[serde(default = "two")]
    pub levels: u32,
    /// Whether each refinement also halves `simulation.dt_s`. Default false.
    #[serde(default)]
    pub dt: bool,
}

impl Default for Convergence {
    fn default() -> Self {
        Convergence { samples: 1, levels: 2, dt: false }
    }
}

/// The most refinements a study may ask for (elements x16).
pub const MAX_LEVELS: u32 = 4;

impl Convergence {
    /// Checks a `convergence` section against its study.
    pub(crate) fn check(&self, study: &Study, replicates: u64) -> Result<(), crate::error::StudyError> {
        if study.boundary.is_some() || study.sensitivity.is_some() {
            return Err(crate::error::StudyError::invalid(
                "convergence",
                "numerical error bars are computed for grid and random studies; a boundary or sensitivity \
                 study has none yet (run `stickslip converge` on a grid study at the same settings)",
            ));
        }
        if self.samples == 0 || self.samples > replicates {
            return Err(crate::error::StudyError::invalid(
                "convergence.samples",
                format!(
                    "must be between 1 and the replicates per grid point ({replicates}), got {}",
                    self.samples
                ),
            ));
        }
        if self.levels == 0 || self.levels > MAX_LEVELS {
            return Err(crate::error::StudyError::invalid(
                "convergence.levels",
                format!("must be between 1 and {MAX_LEVELS}, got {}", self.levels),
            ));
        }
        Ok(())
    }
}

fn two() -> u32 {
    2
}

/// The boundary finder (docs/study.md section 1): along `axis`, run `scan` evenly spaced
/// points from `from` to `to` (inclusive), then bisect every change of regime between
/// neighbours until its bracket is at most `tolerance` wide.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Boundary {
    /// The parameter path to search along (not also a grid axis), e.g. `table.speed_rpm`.
    pub axis: String,
    /// The lower end of the search, in the parameter's unit.
    pub from: f64,
    /// The upper end of the search (above `from`).
    pub to: f64,
    /// Scan points, at least 2, `from` and `to` included. Default 13.
    #[serde(default = "default_scan")]
    pub scan: u64,
    /// The widest bracket a transition is reported with, in the parameter's unit.
    pub tolerance: f64,
    /// Depths probed inside scan intervals whose ends agree, so that windows of another
    /// regime down to spacing / 2^probes wide are found: 0 (none); more than the
    /// bisection depth probes to the depth. Default 2 (three probes in each such interval).
    #[serde(default = "default_probes")]
    pub probes: u32,
}

fn default_scan() -> u64 {
    13
}

fn default_probes() -> u32 {
    2
}

fn default_bootstrap() -> u64 {
    1000
}

fn default_confidence() -> f64 {
    0.95
}

/// How the random design's unit-cube points are drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Independent uniforms, one stream per replicate.
    #[default]
    MonteCarlo,
    /// One point in each of `samples` equal strata of every dimension.
    LatinHypercube,
    /// Sobol' points with Joe-Kuo direction numbers (`samples` a power of two).
    Sobol,
}

/// A distribution, with optional truncation to `[min, max]` where not already bounded.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "dist", rename_all = "snake_case", deny_unknown_fields)]
pub enum Distribution {
    /// Uniform on [min, max].
    Uniform {
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
    /// Normal(mean, std), truncated to [min, max] when given.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation (> 0).
        std: f64,
        /// Optional lower truncation.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        min: Option<f64>,
        /// Optional upper truncation.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        max: Option<f64>,
    },
    /// Lognormal by `{median, sigma_ln}` or by `{mean, std}` of the variable itself.
    Lognormal {
        /// Median exp(mu).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        median: Option<f64>,
        /// Standard deviation of ln x.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        sigma_ln: Option<f64>,
        /// Mean of x.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        mean: Option<f64>,
        /// Standard deviation of x.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        std: Option<f64>,
        /// Optional lower truncation.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        min: Option<f64>,
        /// Optional upper truncation.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        max: Option<f64>,
    },
    /// Triangular on [min, max] with mode `mode`.
    Triangular {
        /// Lower bound.
        min: f64,
        /// Most likely value.
        mode: f64,
        /// Upper bound.
        max: f64,
    },
}

/// What to write.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// Output directory. Default `results/<name>/`.
    #[serde(default)]
    pub dir: Option<String>,
    /// Time series to keep.
    #[serde(default)]
    pub timeseries: Option<TimeseriesOutput>,
}

/// Which samples keep a time series, and how finely.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TimeseriesOutput {
    /// Sample indices.
    pub samples: Vec<u64>,
    /// Keep every n-th step (default 1).
    #[serde(default = "one")]
    pub every: u64,
}

fn one() -> u64 {
    1
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::StudyError;
    use crate::words::nearest;

    fn invalid(text: &str) -> (String, String) {
        match Study::from_json(text) {
            Err(StudyError::Invalid { path, message }) => (path, message),
            other => panic!("expected invalid, got {other:?}"),
        }
    }

    #[test]
    fn the_example_of_study_md_parses() {
        let text = r#"{
          "name": "table-speed-map",
          "model": { "bit": { "friction": 0.5 }, "damping": { "torsional_ratio": 0.05 } },
          "simulation": { "duration_s": 60, "dt_s": 0.001, "skip_s": 20, "elements": 20 },
          "grid": {
            "table.speed_rpm": { "from": 30, "to": 150, "steps": 25 },
            "wob.amplitude_n": [0, 7500, 15000]
          },
          "random": {
            "samples": 64, "seed": 2024, "method": "latin_hypercube",
            "parameters": {
              "bit.friction": { "dist": "normal", "mean": 0.5, "std": 0.05, "min": 0.3, "max": 0.7 },
              "bit.static_torque_nm": { "dist": "lognormal", "median": 5400, "sigma_ln": 0.1 }
            }
          },
          "output": { "dir": "results/x", "timeseries": { "samples": [0], "every": 10 } }
        }"#;
        let s = Study::from_json(text).unwrap();
        assert_eq!(s.grid.0[0].0, "table.speed_rpm");
        assert_eq!(s.grid.0[1].1, Axis::List(vec![0.0, 7500.0, 15000.0]));
        assert_eq!(s.random.as_ref().unwrap().method, Some(Method::LatinHypercube));
        assert_eq!(s.output.timeseries.unwrap().every, 10);
    }

    #[test]
    fn unknown_fields_suggest_the_nearest_name() {
        let (path, message) = invalid(r#"{"name": "x", "model": {"bit": {"frction": 0.4}}}"#);
        assert_eq!(path, "model.bit.frction");
        assert!(message.contains("did you mean `friction`"), "{message}");
        let (path, message) = invalid(
            r#"{"name": "x", "random": {"samples": 4, "seed": 1, "method": "sobl", "parameters": {}}}"#,
        );
        assert_eq!(path, "random.method");
        assert!(message.contains("did you mean `sobol`"), "{message}");
    }

    #[test]
    fn malformed_json_gives_line_and_column() {
        let (_, message) = invalid("{\n  \"name\": \"x\",\n  \"grid\": {\n}");
        assert!(message.contains("line 4"), "{message}");
    }

    /// Issue 28: serde's words ("expected internally tagged enum Distribution",
    /// "expected u64", "expected struct Simulation") are said in the study file's, and a
    /// long bad value is cut.
    #[test]
    fn type_errors_are_said_in_the_files_words_and_long_values_cut() {
        let (path, message) =
            invalid(r#"{"name": "x", "random": {"samples": -2, "seed": 1, "parameters": {}}}"#);
        assert_eq!(
            (path.as_str(), message.as_str()),
            ("random.samples", "must be a whole number, 0 or more, got the number -2")
        );
        let (_, message) = invalid(r#"{"name": "x", "simulation": 3}"#);
        assert_eq!(
            message,
            "must be an object of its fields (`stickslip schema` lists them), got the number 3"
        );
        let long = "y".repeat(100_000);
        let (_, message) =
            invalid(&format!(r#"{{"name": "x", "model": {{"bit": {{"friction": "{long}"}}}}}}"#));
        assert!(message.len() < 200 && message.ends_with("characters more)"), "{}", &message[..100]);
        assert!(!message.contains("expected"), "{message}");
    }

    #[test]
    fn a_missing_seed_is_named() {
        let (path, message) = invalid(r#"{"name": "x", "random": {"samples": 4, "parameters": {}}}"#);
        assert_eq!(path, "random.seed");
        assert!(message.contains("reproducible"), "{message}");
    }

    #[test]
    fn a_bad_axis_says_what_is_allowed() {
        let (path, message) = invalid(r#"{"name": "x", "grid": {"table.speed_rpm": {"from": 1, "to": 2}}}"#);
        assert_eq!(path, "grid.table.speed_rpm");
        assert!(message.contains("steps"), "{message}");
    }

    #[test]
    fn nearest_name_is_found_only_when_near() {
        assert_eq!(nearest("frction", ["friction", "radius_m"]), Some("friction"));
        assert_eq!(nearest("zzzzzzzzzz", ["friction", "radius_m"]), None);
    }
}
