//! `sarcoach-config`: reads sarcoach's parameter files — YAML in the ROS 2 parameter-file layout
//! (`node_name:\n  ros__parameters:\n    key: value`) — into the typed parameter structs of the
//! core crates, and validates them.
//!
//! Blocks: `/**` (parameters every node reads: [`CommonParams`]), `simulator` ([`SimParams`]), `learner` ([`LearnerParams`]) and
//! `advisor` ([`AdvisorParams`]). Each block must be given exactly once across the files; an unknown
//! block or key, a missing key, a value of the wrong type or a broken constraint is an error that
//! names the file (and, from the YAML parser, the key path and line). This crate does file I/O and
//! is therefore not part of the pure core.

use sarcoach_advisor::AdvisorParams;
use sarcoach_core::{CommonParams, ParamError};
use sarcoach_learn::LearnerParams;
use sarcoach_sim::SimParams;
use serde::Deserialize;
use std::path::{Path, PathBuf};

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
}

/// A parameter-file problem.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read parameter file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// YAML syntax, unknown/missing key or wrong type.
    #[error("{path}: {source}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's message (key path, line and column).
        source: serde_yaml_ng::Error,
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
    /// A block is in none of the files.
    #[error("parameter block `{block}` is missing (files read: {files})")]
    Missing {
        /// Block name.
        block: &'static str,
        /// The files read.
        files: String,
    },
    /// A constraint is broken.
    #[error("{origin}: {source}")]
    Invalid {
        /// Where the offending values came from.
        origin: String,
        /// The constraint.
        source: ParamError,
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

fn put<T>(slot: &mut Option<(T, PathBuf)>, value: Option<Block<T>>, block: &'static str, path: &Path) -> Result<(), ConfigError> {
    if let Some(b) = value {
        if let Some((_, first)) = slot {
            return Err(ConfigError::Duplicate { block, first: first.clone(), second: path.to_path_buf() });
        }
        *slot = Some((b.parameters, path.to_path_buf()));
    }
    Ok(())
}

/// Parses parameter-file texts `(name, text)`; `name` is used in messages.
pub fn parse(sources: &[(PathBuf, String)]) -> Result<Params, ConfigError> {
    let mut common = None;
    let mut simulator = None;
    let mut advisor = None;
    let mut learner = None;
    for (path, text) in sources {
        let f: FileLayout =
            serde_yaml_ng::from_str(text).map_err(|source| ConfigError::Parse { path: path.clone(), source })?;
        put(&mut common, f.common, "/**", path)?;
        put(&mut simulator, f.simulator, "simulator", path)?;
        put(&mut advisor, f.advisor, "advisor", path)?;
        put(&mut learner, f.learner, "learner", path)?;
    }
    let files = || sources.iter().map(|(p, _)| p.display().to_string()).collect::<Vec<_>>().join(", ");
    let missing = |block| ConfigError::Missing { block, files: files() };
    let (common, common_path) = common.ok_or_else(|| missing("/**"))?;
    let (simulator, sim_path) = simulator.ok_or_else(|| missing("simulator"))?;
    let (advisor, adv_path) = advisor.ok_or_else(|| missing("advisor"))?;
    let (learner, learner_path) = learner.ok_or_else(|| missing("learner"))?;
    let invalid = |origin: String| move |source| ConfigError::Invalid { origin, source };
    common.validate().map_err(invalid(common_path.display().to_string()))?;
    simulator.validate().map_err(invalid(sim_path.display().to_string()))?;
    advisor
        .validate(&common)
        .map_err(invalid(format!("{} (with {})", adv_path.display(), common_path.display())))?;
    learner.validate().map_err(invalid(learner_path.display().to_string()))?;
    Ok(Params { common, simulator, advisor, learner })
}

/// Reads and parses parameter files.
pub fn load(paths: &[PathBuf]) -> Result<Params, ConfigError> {
    let mut sources = Vec::with_capacity(paths.len());
    for p in paths {
        let text = std::fs::read_to_string(p).map_err(|source| ConfigError::Io { path: p.clone(), source })?;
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
    if local.join("common.yaml").is_file() { local } else { PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../params")) }
}

/// The shipped files in `dir`: `common.yaml`, `simulator.yaml`, `advisor.yaml`, `learner.yaml`.
pub fn default_files(dir: &Path) -> Vec<PathBuf> {
    ["common.yaml", "simulator.yaml", "advisor.yaml", "learner.yaml"].iter().map(|f| dir.join(f)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped() -> Vec<(PathBuf, String)> {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../params");
        default_files(&dir).into_iter().map(|p| (p.clone(), std::fs::read_to_string(&p).unwrap())).collect()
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
        let e = parse(&edit(2, "      r_stop_m: 1.0", "      r_stop_m: 1.0\n      r_stpo_m: 1.0")).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("advisor.yaml") && msg.contains("r_stpo_m"), "{msg}");
    }

    #[test]
    fn missing_key_is_an_error() {
        let e = parse(&edit(1, "      goal_reward: 50.0", "")).unwrap_err().to_string();
        assert!(e.contains("simulator.yaml") && e.contains("goal_reward"), "{e}");
    }

    #[test]
    fn wrong_type_is_an_error() {
        let e = parse(&edit(0, "num_rays: 36", "num_rays: many")).unwrap_err().to_string();
        assert!(e.contains("common.yaml") && e.contains("num_rays"), "{e}");
    }

    #[test]
    fn unknown_block_and_duplicates_and_missing() {
        let mut s = shipped();
        s[2].1.push_str("\nplanner:\n  ros__parameters:\n    x: 1\n");
        assert!(parse(&s).unwrap_err().to_string().contains("planner"));
        let mut s = shipped();
        s.push(s[1].clone());
        assert!(matches!(parse(&s).unwrap_err(), ConfigError::Duplicate { block: "simulator", .. }));
        let s = shipped()[..2].to_vec();
        assert!(matches!(parse(&s).unwrap_err(), ConfigError::Missing { block: "advisor", .. }));
    }

    #[test]
    fn broken_constraints_name_the_constraint() {
        let cases: [(usize, &str, &str, &str); 6] = [
            (2, "r_avoid_m: 2.0", "r_avoid_m: 6.0", "r_stop_m < r_avoid_m < r_clear_m"),
            (2, "v_avoid_mps: 2.0", "v_avoid_mps: 0.1", "v_stop <= v_avoid <= v_clear <= v_max (eq. 4)"),
            (2, "critical: 0.05", "critical: 0.3", "b_warn > b_crit"),
            (2, "nominal: { avoid: 0.15", "nominal: { avoid: 0.25", "weights.nominal in [0,1] summing to 1"),
            (1, "obstacle_density: 0.2", "obstacle_density: 0.6", "0 <= world.obstacle_density <= 0.5"),
            (1, "num_goals: 3", "num_goals: 0", "scenario.num_goals >= 1"),
        ];
        for (file, from, to, constraint) in cases {
            let e = parse(&edit(file, from, to)).unwrap_err();
            let msg = e.to_string();
            assert!(matches!(e, ConfigError::Invalid { .. }) && msg.contains(constraint), "{to}: {msg}");
        }
    }

    #[test]
    fn missing_file_is_an_io_error() {
        let e = load(&[PathBuf::from("/nonexistent/common.yaml")]).unwrap_err();
        assert!(e.to_string().contains("/nonexistent/common.yaml"));
    }
}
