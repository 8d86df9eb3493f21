//! The parameters of the methods beyond the paper (`params/coaching.yaml`, block `coaching`):
//! read only by `sarcoach train` and `sarcoach evaluate` of those methods, so no method of the
//! paper's parameters or fingerprints depend on them. A guided learner (docs/design.md §L11,
//! §L12) keeps the values it was trained with beside its checkpoint (`guidance.json`): a resumed
//! training and every evaluation use those, whatever the file says now.

use crate::ScenarioArgs;
use crate::episode::Method;
use anyhow::{Context, Result};
use sarcoach_episode::jump_start::JumpStartParams;
use sarcoach_learn::params::{BehaviourCloningParams, ResidualParams};
use sarcoach_learn::{Agent, GuidanceParams};
use std::path::{Path, PathBuf};

/// The `coaching` block of a parameter file (ROS 2 layout).
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct CoachingFile {
    coaching: CoachingBlock,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct CoachingBlock {
    #[serde(rename = "ros__parameters")]
    parameters: CoachingParams,
}

/// Everything in the `coaching` block.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoachingParams {
    /// The jump-start hand-over (docs/design.md §L9).
    pub jump_start: JumpStartParams,
    /// Advisor-regularised SAC (docs/design.md §L11).
    pub behaviour_cloning: BehaviourCloningParams,
    /// Residual SAC (docs/design.md §L12).
    pub residual: ResidualParams,
}

impl CoachingParams {
    /// The guided learners' part.
    pub fn guidance(&self) -> GuidanceParams {
        GuidanceParams {
            behaviour_cloning: self.behaviour_cloning.clone(),
            residual: self.residual.clone(),
        }
    }
}

/// The coaching parameters: `file`, else `coaching.yaml` beside the first parameter file of
/// `scenario`.
pub fn load(scenario: &ScenarioArgs, file: Option<&Path>) -> Result<CoachingParams> {
    let path: PathBuf = match file {
        Some(p) => p.to_path_buf(),
        None => scenario
            .files()
            .first()
            .and_then(|f| f.parent())
            .map(|d| d.join("coaching.yaml"))
            .context("no parameter directory for coaching.yaml; give --coaching-file")?,
    };
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let f: CoachingFile =
        serde_yaml_ng::from_str(&text).with_context(|| format!("{}", path.display()))?;
    let p = f.coaching.parameters;
    p.guidance()
        .validate()
        .with_context(|| format!("{}", path.display()))?;
    Ok(p)
}

/// Gives a guided `agent` its parameters (nothing for any other method) and returns them.
pub fn equip(
    agent: &mut Agent,
    method: Method,
    params: GuidanceParams,
) -> Result<Option<GuidanceParams>> {
    if !method.guided() {
        return Ok(None);
    }
    agent
        .set_guidance(params.clone())
        .with_context(|| format!("--method {}", method.name()))?;
    Ok(Some(params))
}
