//! `sarcoach-config`: reads sarcoach's parameter files — YAML in the ROS 2 parameter-file layout
//! (`node_name:\n  ros__parameters:\n    key: value`) — into the typed parameter structs of the
//! core crates, and validates them.
//!
//! Blocks: `/**` (parameters every node reads: [`CommonParams`]), `simulator` ([`SimParams`]), `learner` ([`LearnerParams`]) and
//! `advisor` ([`AdvisorParams`]). The in-process harness reads them all ([`Params`]); a node
//! process reads `/**` and its own ([`SimulatorSide`], [`AdvisorSide`], [`LearnerSide`]). Each
//! block must be given exactly once across the files; an unknown
//! block or key, a missing key, a value of the wrong type or a broken constraint is an error that
//! names the file (and, from the YAML parser, the key path and line). This crate does file I/O and
//! is therefore not part of the pure core.

use sarcoach_advisor::AdvisorParams;
use sarcoach_core::{CommonParams, ParamError};
use sarcoach_learn::LearnerParams;
use sarcoach_sim::SimParams;
use serde::Deserialize;
use std::path::{Path, PathBuf};

pub mod tree;

/// The resolved parameter set of a run.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Params {
    /// `/**` block.
    pub common: CommonParams,
    /// `simulator` block.
    pub simulator: SimParams,
    /// `advisor` block.
    pub advisor: AdvisorParams,
    /// The `learner` block.
    pub learner: LearnerParams,
}

impl Params {
    /// Validates every block and the constraints between them.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.common.validate()?;
        self.simulator.validate()?;
        self.advisor.validate(&self.common)?;
        self.learner.validate()
    }

    /// Every numeric parameter with its declared interval, as `(block, bound)`; the block is
    /// `common` (the `/**` block), `simulator`, `advisor` or `learner`, as [`set`] names it.
    pub fn bounds(&self) -> Vec<(&'static str, sarcoach_core::params::Bound)> {
        let tag = |block: &'static str| move |b| (block, b);
        self.common
            .bounds()
            .into_iter()
            .map(tag("common"))
            .chain(self.simulator.bounds().into_iter().map(tag("simulator")))
            .chain(self.advisor.bounds().into_iter().map(tag("advisor")))
            .chain(self.learner.bounds().into_iter().map(tag("learner")))
            .collect()
    }

    /// The learner's part of the set (what the learner node would load).
    pub fn learner_side(&self) -> LearnerSide {
        LearnerSide {
            common: self.common.clone(),
            learner: self.learner.clone(),
        }
    }

    /// The advisor's part of the set (what the advisor node would load).
    pub fn advisor_side(&self) -> AdvisorSide {
        AdvisorSide {
            common: self.common.clone(),
            advisor: self.advisor.clone(),
        }
    }
}

/// A parameter-file problem.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read parameter file {path}: {cause}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why (in the message, not a `source()`: `{:#}` would print it twice).
        cause: std::io::Error,
    },
    /// YAML syntax, unknown/missing key or wrong type.
    #[error("{path}: {cause}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's message (key path, line and column).
        cause: serde_yaml_ng::Error,
    },
    /// A block is in two files.
    #[error("parameter block `{block}` is given twice: in {first} and in {second}")]
    Duplicate {
        /// Block name.
        block: &'static str,
        /// First file.
        first: PathBuf,
        /// Second file.
        second: PathBuf,
    },
    /// A merged parameter tree has a key of the wrong type, an unknown key or a missing one.
    #[error("{}: {}{cause}", origin.display(), if key.is_empty() { String::new() } else { format!("{key}: ") })]
    Typed {
        /// What the tree was merged from.
        origin: PathBuf,
        /// The dotted key, block first (empty: the top level).
        key: String,
        /// What is wrong.
        cause: serde_yaml_ng::Error,
    },
    /// A block is in none of the files.
    #[error("parameter block `{block}` is missing (files read: {files})")]
    Missing {
        /// Block name.
        block: &'static str,
        /// The files read.
        files: String,
    },
    /// A `--set key=value` override that cannot be applied.
    #[error("--set {key}={value}: {reason}")]
    Override {
        /// The dotted key.
        key: String,
        /// The value as given.
        value: String,
        /// Why.
        reason: String,
    },
    /// A constraint is broken.
    #[error("{origin}: {cause}")]
    Invalid {
        /// Where the offending values came from.
        origin: String,
        /// The constraint.
        cause: ParamError,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Block<T> {
    #[serde(rename = "ros__parameters")]
    parameters: T,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileLayout {
    #[serde(rename = "/**")]
    common: Option<Block<CommonParams>>,
    simulator: Option<Block<SimParams>>,
    advisor: Option<Block<AdvisorParams>>,
    learner: Option<Block<LearnerParams>>,
}

fn put<T>(
    slot: &mut Option<(T, PathBuf)>,
    value: Option<Block<T>>,
    block: &'static str,
    path: &Path,
) -> Result<(), ConfigError> {
    if let Some(b) = value {
        if let Some((_, first)) = slot {
            return Err(ConfigError::Duplicate {
                block,
                first: first.clone(),
                second: path.to_path_buf(),
            });
        }
        *slot = Some((b.parameters, path.to_path_buf()));
    }
    Ok(())
}

/// The blocks a set of parameter files gives, each validated (`advisor` together with `/**`).
/// A node process takes `/**` and its own block from it ([`SimulatorSide`], [`AdvisorSide`],
/// [`LearnerSide`]); the in-process harness takes them all ([`parse`]).
#[derive(Debug, Clone)]
pub struct Blocks {
    /// `/**` (always required).
    pub common: CommonParams,
    /// `simulator`, if given.
    pub simulator: Option<SimParams>,
    /// `advisor`, if given.
    pub advisor: Option<AdvisorParams>,
    /// `learner`, if given.
    pub learner: Option<LearnerParams>,
    files: String,
}

impl Blocks {
    fn missing(&self, block: &'static str) -> ConfigError {
        ConfigError::Missing {
            block,
            files: self.files.clone(),
        }
    }
}

/// Parses parameter-file texts `(name, text)` (`name` is used in messages): `/**` is required,
/// the other blocks are validated when given.
pub fn parse_blocks(sources: &[(PathBuf, String)]) -> Result<Blocks, ConfigError> {
    let mut layouts = Vec::with_capacity(sources.len());
    for (path, text) in sources {
        let f: FileLayout = serde_yaml_ng::from_str(text).map_err(|cause| ConfigError::Parse {
            path: path.clone(),
            cause,
        })?;
        layouts.push((path.clone(), f));
    }
    blocks_of(layouts)
}

/// Types a merged parameter tree (node name → its `ros__parameters`, as [`tree`] builds it) the
/// way [`parse_blocks`] types files, without going back to text; `origin` names the tree in
/// messages. Blocks other than `/**`, `simulator`, `advisor` and `learner` are an error.
pub fn blocks_from_tree(
    origin: PathBuf,
    blocks: Vec<(String, serde_yaml_ng::Mapping)>,
) -> Result<Blocks, ConfigError> {
    use serde_yaml_ng::{Mapping, Value};
    let mut doc = Mapping::new();
    for (name, params) in blocks {
        let mut b = Mapping::new();
        b.insert("ros__parameters".into(), Value::Mapping(params));
        doc.insert(name.into(), Value::Mapping(b));
    }
    let f: FileLayout = serde_path_to_error::deserialize(Value::Mapping(doc)).map_err(|e| {
        // `simulator.ros__parameters.world.x` → `simulator.world.x`.
        let key = e
            .path()
            .iter()
            .map(|s| s.to_string())
            .filter(|s| s != "ros__parameters")
            .collect::<Vec<_>>()
            .join(".");
        ConfigError::Typed {
            origin: origin.clone(),
            key,
            cause: e.into_inner(),
        }
    })?;
    blocks_of(vec![(origin, f)])
}

fn blocks_of(layouts: Vec<(PathBuf, FileLayout)>) -> Result<Blocks, ConfigError> {
    let mut common = None;
    let mut simulator = None;
    let mut advisor = None;
    let mut learner = None;
    let files = layouts
        .iter()
        .map(|(p, _)| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ");
    for (path, f) in layouts {
        put(&mut common, f.common, "/**", &path)?;
        put(&mut simulator, f.simulator, "simulator", &path)?;
        put(&mut advisor, f.advisor, "advisor", &path)?;
        put(&mut learner, f.learner, "learner", &path)?;
    }
    let (common, common_path) = common.ok_or_else(|| ConfigError::Missing {
        block: "/**",
        files: files.clone(),
    })?;
    let invalid = |origin: String| move |cause| ConfigError::Invalid { origin, cause };
    common
        .validate()
        .map_err(invalid(common_path.display().to_string()))?;
    if let Some((s, path)) = &simulator {
        s.validate().map_err(invalid(path.display().to_string()))?;
    }
    if let Some((a, path)) = &advisor {
        a.validate(&common).map_err(invalid(format!(
            "{} (with {})",
            path.display(),
            common_path.display()
        )))?;
    }
    if let Some((l, path)) = &learner {
        l.validate().map_err(invalid(path.display().to_string()))?;
    }
    Ok(Blocks {
        common,
        simulator: simulator.map(|b| b.0),
        advisor: advisor.map(|b| b.0),
        learner: learner.map(|b| b.0),
        files,
    })
}

/// Parses parameter-file texts `(name, text)` into a run's whole set; every block is required.
pub fn parse(sources: &[(PathBuf, String)]) -> Result<Params, ConfigError> {
    let b = parse_blocks(sources)?;
    let simulator = b.simulator.clone().ok_or_else(|| b.missing("simulator"))?;
    let advisor = b.advisor.clone().ok_or_else(|| b.missing("advisor"))?;
    let learner = b.learner.clone().ok_or_else(|| b.missing("learner"))?;
    Ok(Params {
        common: b.common,
        simulator,
        advisor,
        learner,
    })
}

/// What the simulator node loads: `/**` and `simulator`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SimulatorSide {
    /// `/**` block.
    pub common: CommonParams,
    /// `simulator` block.
    pub simulator: SimParams,
}

/// What the advisor node loads: `/**` and `advisor`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AdvisorSide {
    /// `/**` block.
    pub common: CommonParams,
    /// `advisor` block.
    pub advisor: AdvisorParams,
}

/// What the learner node loads: `/**` and `learner` (no advisor parameter: the advice carries
/// what the learner needs of the advisor, docs/design.md §A8).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LearnerSide {
    /// `/**` block.
    pub common: CommonParams,
    /// `learner` block.
    pub learner: LearnerParams,
}

impl TryFrom<Blocks> for SimulatorSide {
    type Error = ConfigError;
    fn try_from(b: Blocks) -> Result<Self, ConfigError> {
        let simulator = b.simulator.clone().ok_or_else(|| b.missing("simulator"))?;
        Ok(SimulatorSide {
            common: b.common,
            simulator,
        })
    }
}

impl TryFrom<Blocks> for AdvisorSide {
    type Error = ConfigError;
    fn try_from(b: Blocks) -> Result<Self, ConfigError> {
        let advisor = b.advisor.clone().ok_or_else(|| b.missing("advisor"))?;
        Ok(AdvisorSide {
            common: b.common,
            advisor,
        })
    }
}

impl TryFrom<Blocks> for LearnerSide {
    type Error = ConfigError;
    fn try_from(b: Blocks) -> Result<Self, ConfigError> {
        let learner = b.learner.clone().ok_or_else(|| b.missing("learner"))?;
        Ok(LearnerSide {
            common: b.common,
            learner,
        })
    }
}

impl TryFrom<Blocks> for CommonParams {
    type Error = ConfigError;
    fn try_from(b: Blocks) -> Result<Self, ConfigError> {
        Ok(b.common)
    }
}

/// `params` with one parameter replaced: `key` is `block.path.to.key` with block `common` (the
/// `/**` block), `simulator`, `advisor` or `learner`; `value` is YAML (`true`, `0.5`, `[1, 2]`).
/// The key must exist and name one parameter, the value must have its type, and the result must
/// validate; otherwise the error names the key.
pub fn set(params: &Params, key: &str, value: &str) -> Result<Params, ConfigError> {
    use serde_yaml_ng::Value;
    let err = |reason: String| ConfigError::Override {
        key: key.to_string(),
        value: value.to_string(),
        reason,
    };
    let Value::Mapping(mut whole) =
        serde_yaml_ng::to_value(params).map_err(|e| err(e.to_string()))?
    else {
        return Err(err("the parameter set is not a mapping".into()));
    };
    let key_path = key
        .strip_prefix("/**.")
        .map(|k| format!("common.{k}"))
        .unwrap_or_else(|| key.to_string());
    tree::set(&mut whole, &key_path, value).map_err(|e| err(e.to_string()))?;
    let out: Params = serde_yaml_ng::from_value(Value::Mapping(whole))
        .map_err(|e| err(format!("wrong type: {e}")))?;
    out.validate().map_err(|e| err(e.to_string()))?;
    Ok(out)
}

/// Reads and parses parameter files.
pub fn load(paths: &[PathBuf]) -> Result<Params, ConfigError> {
    let mut sources = Vec::with_capacity(paths.len());
    for p in paths {
        let text = std::fs::read_to_string(p).map_err(|cause| ConfigError::Io {
            path: p.clone(),
            cause,
        })?;
        sources.push((p.clone(), text));
    }
    parse(&sources)
}

/// Where the default parameter files are: `$SARCOACH_PARAMS_DIR`, else `./params` if it holds
/// `common.yaml`, else the `params/` of the source tree this binary was built from.
pub fn default_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("SARCOACH_PARAMS_DIR") {
        return PathBuf::from(d);
    }
    let local = PathBuf::from("params");
    if local.join("common.yaml").is_file() {
        local
    } else {
        source_dir()
    }
}

/// The `params/` of the source tree this crate was built from (tests, benchmarks, and the last
/// resort of [`default_dir`]).
pub fn source_dir() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../params"))
}

/// The shipped files in `dir`: `common.yaml`, `simulator.yaml`, `advisor.yaml`, `learner.yaml`.
pub fn default_files(dir: &Path) -> Vec<PathBuf> {
    [
        "common.yaml",
        "simulator.yaml",
        "advisor.yaml",
        "learner.yaml",
    ]
    .iter()
    .map(|f| dir.join(f))
    .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped() -> Vec<(PathBuf, String)> {
        let dir = source_dir();
        default_files(&dir)
            .into_iter()
            .map(|p| (p.clone(), std::fs::read_to_string(&p).unwrap()))
            .collect()
    }

    fn edit(file: usize, from: &str, to: &str) -> Vec<(PathBuf, String)> {
        let mut s = shipped();
        assert!(s[file].1.contains(from), "fixture text `{from}` not found");
        s[file].1 = s[file].1.replacen(from, to, 1);
        s
    }

    #[test]
    fn shipped_files_load_with_table1_values() {
        let p = parse(&shipped()).unwrap();
        // Spot checks against Table I of the paper.
        assert_eq!(p.advisor.clearance.r_stop_m, 1.0);
        assert_eq!(p.advisor.weights.emergency.avoid, 0.55);
        assert_eq!(p.advisor.sector.avoidance_half_width_deg, 18.0); // π/10
        assert_eq!(p.simulator.reward.collision_penalty, 200.0);
        assert_eq!(p.simulator.reward.battery_drop_threshold, 0.004);
        assert_eq!(p.common.lidar.num_rays, 36);
        assert_eq!(p.common.mission.max_steps, 800);
    }

    #[test]
    fn unknown_key_names_file_and_key() {
        let e = parse(&edit(
            2,
            "      r_stop_m: 1.0",
            "      r_stop_m: 1.0\n      r_stpo_m: 1.0",
        ))
        .unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("advisor.yaml") && msg.contains("r_stpo_m"),
            "{msg}"
        );
    }

    #[test]
    fn missing_key_is_an_error() {
        let e = parse(&edit(1, "      goal_reward: 50.0", ""))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("simulator.yaml") && e.contains("goal_reward"),
            "{e}"
        );
    }

    #[test]
    fn wrong_type_is_an_error() {
        let e = parse(&edit(0, "num_rays: 36", "num_rays: many"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("common.yaml") && e.contains("num_rays"), "{e}");
    }

    #[test]
    fn unknown_block_and_duplicates_and_missing() {
        let mut s = shipped();
        s[2].1
            .push_str("\nplanner:\n  ros__parameters:\n    x: 1\n");
        assert!(parse(&s).unwrap_err().to_string().contains("planner"));
        let mut s = shipped();
        s.push(s[1].clone());
        assert!(matches!(
            parse(&s).unwrap_err(),
            ConfigError::Duplicate {
                block: "simulator",
                ..
            }
        ));
        let s = shipped()[..2].to_vec();
        assert!(matches!(
            parse(&s).unwrap_err(),
            ConfigError::Missing {
                block: "advisor",
                ..
            }
        ));
    }

    #[test]
    fn broken_constraints_name_the_constraint() {
        let cases: [(usize, &str, &str, &str); 9] = [
            (
                2,
                "r_avoid_m: 2.0",
                "r_avoid_m: 6.0",
                "r_stop_m < r_avoid_m < r_clear_m",
            ),
            (
                2,
                "r_clear_m: 5.0",
                "r_clear_m: 12.0",
                "clearance.r_clear_m <= lidar.max_range_m",
            ),
            (
                2,
                "v_avoid_mps: 2.0",
                "v_avoid_mps: 0.1",
                "v_stop <= v_avoid <= v_clear <= v_max (eq. 4)",
            ),
            (
                2,
                "critical: 0.05",
                "critical: 0.3",
                "battery.warn > battery.critical",
            ),
            (
                2,
                "nominal: { avoid: 0.15",
                "nominal: { avoid: 0.25",
                "weights.nominal sum to 1",
            ),
            (
                1,
                "obstacle_density: 0.2",
                "obstacle_density: 0.6",
                "world.obstacle_density = 0.6: must be in [0, 0.5]",
            ),
            (
                1,
                "num_goals: 3",
                "num_goals: 0",
                "scenario.num_goals = 0: must be in [1, 64] goals",
            ),
            (
                1,
                "capacity: 1.0",
                "capacity: 2.0",
                "battery.capacity = 2: must be in (0, 1]",
            ),
            (
                0,
                "workspace_size_m: 100.0",
                "workspace_size_m: 100.5",
                "whole number of 1 m cells",
            ),
        ];
        for (file, from, to, constraint) in cases {
            let e = parse(&edit(file, from, to)).unwrap_err();
            let msg = e.to_string();
            assert!(
                matches!(e, ConfigError::Invalid { .. }) && msg.contains(constraint),
                "{to}: {msg}"
            );
        }
    }

    #[test]
    fn set_replaces_one_parameter_and_names_bad_keys() {
        let p = parse(&shipped()).unwrap();
        let flipped = !p.learner.arbitration.explore_outside_avoided;
        let q = set(
            &p,
            "learner.arbitration.explore_outside_avoided",
            &flipped.to_string(),
        )
        .unwrap();
        assert_eq!(q.learner.arbitration.explore_outside_avoided, flipped);
        let mut want = p.clone();
        want.learner.arbitration.explore_outside_avoided = flipped;
        assert_eq!(q, want, "nothing else changes");
        assert_eq!(
            set(&p, "simulator.world.obstacle_spacing_cells", "1")
                .unwrap()
                .simulator
                .world
                .obstacle_spacing_cells,
            1
        );
        assert_eq!(
            set(&p, "/**.lidar.max_range_m", "12.5")
                .unwrap()
                .common
                .lidar
                .max_range_m,
            12.5
        );
        for (key, value, says) in [
            (
                "learner.arbitration.explore_outside",
                "true",
                "no parameter `explore_outside` under `learner.arbitration`",
            ),
            (
                "planner.x",
                "1",
                "no parameter `planner` under the top level",
            ),
            ("advisor.clearance", "1", "is a group of parameters"),
            (
                "advisor.clearance.r_stop_m.x",
                "1",
                "is a parameter, not a group",
            ),
            (
                "learner.arbitration.explore_outside_avoided",
                "maybe",
                "wrong type",
            ),
            (
                "advisor.clearance.r_avoid_m",
                "9.0",
                "r_stop_m < r_avoid_m < r_clear_m",
            ),
        ] {
            let e = set(&p, key, value).unwrap_err().to_string();
            assert!(e.contains(key) && e.contains(says), "{key}: {e}");
        }
    }

    #[test]
    fn battery_drop_threshold_flags_top_speed_while_turning() {
        // Design D4, by hand from the shipped numbers: Δb per step = Δt·(c_h + c_v·v²) + c_ψ·|Δψ|.
        let p = parse(&shipped()).unwrap();
        let b = &p.simulator.battery;
        let (dt, v_max) = (p.common.uav.time_step_s, p.common.uav.v_max_mps);
        let turn_max = p.common.uav.yaw_change_max_deg.to_radians();
        let thr = p.simulator.reward.battery_drop_threshold;
        let drop = |v: f64, turn: f64| {
            dt * (b.hover_rate_per_s + b.speed_coeff_per_s_per_mps2 * v * v)
                + b.turn_cost_per_rad * turn
        };
        // Flat out and turning hard exceeds Δb_thr, so eq. (11)'s battery term can fire in
        // continuous control; flat out straight, or turning hard a level slower, does not.
        assert!(drop(v_max, turn_max) > thr, "{}", drop(v_max, turn_max));
        assert!(drop(v_max, 0.0) < thr, "{}", drop(v_max, 0.0));
        assert!(
            drop(0.9 * v_max, turn_max) < thr,
            "{}",
            drop(0.9 * v_max, turn_max)
        );
    }

    #[test]
    fn missing_file_is_an_io_error() {
        let e = load(&[PathBuf::from("/nonexistent/common.yaml")]).unwrap_err();
        assert!(e.to_string().contains("/nonexistent/common.yaml"));
    }

    /// The numeric leaves of a YAML tree, as dotted keys.
    fn numeric_keys(prefix: &str, v: &serde_yaml_ng::Value, out: &mut Vec<String>) {
        use serde_yaml_ng::Value;
        match v {
            Value::Mapping(m) => {
                for (k, v) in m {
                    let k = k.as_str().unwrap();
                    numeric_keys(
                        &if prefix.is_empty() {
                            k.to_string()
                        } else {
                            format!("{prefix}.{k}")
                        },
                        v,
                        out,
                    );
                }
            }
            Value::Number(_) => out.push(prefix.to_string()),
            _ => {}
        }
    }

    /// Every numeric key of the shipped files has an interval declared beside it, and every
    /// declared interval is a key of the files; the shipped values lie inside.
    #[test]
    fn every_numeric_parameter_has_a_declared_interval() {
        let p = parse(&shipped()).unwrap();
        let mut in_files = Vec::new();
        for (_, text) in shipped() {
            let doc: serde_yaml_ng::Mapping = serde_yaml_ng::from_str(&text).unwrap();
            for (node, block) in doc {
                let block_name = match node.as_str().unwrap() {
                    "/**" => "common",
                    other => other,
                }
                .to_string();
                let mut keys = Vec::new();
                numeric_keys("", &block["ros__parameters"], &mut keys);
                in_files.extend(keys.into_iter().map(|k| format!("{block_name}.{k}")));
            }
        }
        let mut declared: Vec<String> = p
            .bounds()
            .iter()
            .map(|(block, b)| format!("{block}.{}", b.key))
            .collect();
        in_files.sort();
        declared.sort();
        assert!(in_files.len() > 90, "{in_files:?}");
        assert_eq!(declared, in_files);
        for (block, b) in p.bounds() {
            assert!(
                b.range.contains(b.value),
                "{block}.{}: shipped {} outside {}",
                b.key,
                b.value,
                b.range
            );
        }
    }

    /// Values just outside every declared interval, 1e308 and NaN are refused with an error
    /// that names the key.
    #[test]
    fn every_interval_refuses_values_just_outside_it() {
        let p = parse(&shipped()).unwrap();
        let mut tried = 0;
        for (block, b) in p.bounds() {
            // YAML reads a real only with a fraction.
            let fmt = |x: f64| {
                let s = format!("{x:?}");
                if s.contains('.') {
                    s
                } else {
                    s.replace('e', ".0e")
                }
            };
            let mut outside: Vec<String> = b
                .just_outside()
                .into_iter()
                .map(|v| match v {
                    v if v.is_nan() => ".nan".to_string(),
                    v if b.integer => format!("{v}"),
                    v => fmt(v),
                })
                .collect();
            if !b.integer {
                outside.push("1.0e308".to_string());
            }
            for v in outside {
                let key = format!("{block}.{}", b.key);
                let e = set(&p, &key, &v)
                    .expect_err(&format!("{key} = {v} accepted"))
                    .to_string();
                assert!(
                    e.contains(&format!("{} = ", b.key)) && e.contains("must be in"),
                    "{key} = {v}: {e}"
                );
                tried += 1;
            }
        }
        assert!(tried > 200, "{tried}");
    }
}
