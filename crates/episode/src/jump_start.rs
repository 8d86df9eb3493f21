//! The jump-start hand-over (beyond the paper; Uchendu et al. 2022, "jump-start RL"; docs/design.md
//! §L9): in each training episode the advisor flies the first h steps and the learner the rest,
//! learning from every executed transition. h starts at `initial_steps` and falls to 0 in
//! `stages` equal stages. Stage 0 lasts `window_episodes` episodes and sets the reference success
//! (the rolling success over the stage's last `window_episodes` episodes); every later stage is
//! left once it has flown `window_episodes` episodes and its rolling success reaches `tolerance`
//! × the reference, which then becomes the larger of the two. At h = 0 the learner flies alone.
//!
//! The schedule is a deterministic function of the training outcomes, so a run resumed from its
//! saved [`JumpStart`] goes on exactly as the uninterrupted one.

use anyhow::Result;
use sarcoach_core::params::{Bound, Range, check_bounds, int, real};
use std::collections::VecDeque;

/// The jump-start parameters (`params/coaching.yaml`, block `coaching`, group `jump_start`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JumpStartParams {
    /// h at the start, steps.
    pub initial_steps: u32,
    /// Number of equal stages in which h falls to 0.
    pub stages: u32,
    /// Episodes over which the rolling success of a stage is taken, and the least a stage lasts.
    pub window_episodes: u32,
    /// A stage is left once its rolling success reaches this fraction of the reference.
    pub tolerance: f64,
}

impl JumpStartParams {
    /// The interval of every key.
    pub fn bounds(&self) -> [Bound; 4] {
        [
            int(
                "jump_start.initial_steps",
                self.initial_steps,
                Range::closed(0.0, 10_000_000.0),
                "steps",
            ),
            int(
                "jump_start.stages",
                self.stages,
                Range::closed(1.0, 1000.0),
                "stages",
            ),
            int(
                "jump_start.window_episodes",
                self.window_episodes,
                Range::closed(1.0, 1_000_000.0),
                "episodes",
            ),
            real(
                "jump_start.tolerance",
                self.tolerance,
                Range::left_open(0.0, 1.0),
                "",
            ),
        ]
    }

    /// Checks the values, naming the key.
    pub fn validate(&self) -> Result<()> {
        check_bounds(&self.bounds()).map_err(|e| anyhow::anyhow!("coaching: {e}"))
    }
}

/// The schedule's state (saved beside a checkpoint).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct JumpStart {
    /// The parameters it runs with.
    pub params: JumpStartParams,
    /// Current stage, 0 ..= stages (at `stages`, h = 0).
    pub stage: u32,
    /// Outcomes (success or not) of the current stage's last `window_episodes` episodes.
    pub recent: VecDeque<bool>,
    /// Episodes flown in the current stage.
    pub episodes_in_stage: u32,
    /// The reference rolling success (`None` until stage 0 is over).
    pub reference: Option<f64>,
}

impl JumpStart {
    /// A schedule at stage 0.
    pub fn new(params: JumpStartParams) -> Result<Self> {
        params.validate()?;
        Ok(JumpStart {
            params,
            stage: 0,
            recent: VecDeque::new(),
            episodes_in_stage: 0,
            reference: None,
        })
    }

    /// h for the next episode: the steps the advisor flies first.
    pub fn guide_steps(&self) -> u32 {
        let p = &self.params;
        let left = p.stages.saturating_sub(self.stage);
        (u64::from(p.initial_steps) * u64::from(left) / u64::from(p.stages)) as u32
    }

    /// Records the outcome of the episode just flown with [`JumpStart::guide_steps`]; moves to
    /// the next stage when the rule says so.
    pub fn record(&mut self, success: bool) {
        let p = &self.params;
        if self.stage >= p.stages {
            return;
        }
        self.recent.push_back(success);
        while self.recent.len() > p.window_episodes as usize {
            self.recent.pop_front();
        }
        self.episodes_in_stage += 1;
        if self.episodes_in_stage < p.window_episodes {
            return;
        }
        let rolling = self.recent.iter().filter(|&&s| s).count() as f64 / self.recent.len() as f64;
        let next = match self.reference {
            None => {
                self.reference = Some(rolling);
                true
            }
            Some(r) if rolling >= p.tolerance * r => {
                self.reference = Some(r.max(rolling));
                true
            }
            Some(_) => false,
        };
        if next {
            self.stage += 1;
            self.episodes_in_stage = 0;
            self.recent.clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> JumpStartParams {
        JumpStartParams {
            initial_steps: 200,
            stages: 4,
            window_episodes: 3,
            tolerance: 0.5,
        }
    }

    #[test]
    fn h_falls_in_stages_as_the_learner_keeps_up() {
        let mut j = JumpStart::new(p()).unwrap();
        assert_eq!(j.guide_steps(), 200);
        // Stage 0: three episodes, two successes: reference 2/3; next stage, h = 150.
        for s in [true, false, true] {
            j.record(s);
        }
        assert_eq!(
            (j.stage, j.guide_steps(), j.reference),
            (1, 150, Some(2.0 / 3.0))
        );
        // Stage 1: 0/3 is below 0.5 × 2/3; a fourth episode rolls the window: 1/3 = 0.5 × 2/3 → on.
        for s in [false, false, false] {
            j.record(s);
        }
        assert_eq!(j.stage, 1);
        j.record(true);
        assert_eq!((j.stage, j.guide_steps()), (2, 100));
        assert_eq!(j.reference, Some(2.0 / 3.0));
        // Three successes: reference 1, h 50; three more: h 0, and it stays there.
        for _ in 0..6 {
            j.record(true);
        }
        assert_eq!((j.stage, j.guide_steps(), j.reference), (4, 0, Some(1.0)));
        j.record(false);
        assert_eq!((j.stage, j.guide_steps()), (4, 0));
        // Round trip through JSON (the saved state).
        let back: JumpStart = serde_json::from_str(&serde_json::to_string(&j).unwrap()).unwrap();
        assert_eq!(back, j);
    }

    #[test]
    fn bad_parameters_are_refused_by_name() {
        for (edit, key) in [
            (JumpStartParams { stages: 0, ..p() }, "stages"),
            (
                JumpStartParams {
                    window_episodes: 0,
                    ..p()
                },
                "window_episodes",
            ),
            (
                JumpStartParams {
                    tolerance: 1.5,
                    ..p()
                },
                "tolerance",
            ),
        ] {
            let e = JumpStart::new(edit).unwrap_err().to_string();
            assert!(e.contains(key), "{e}");
        }
    }

    /// Every key has a declared interval, and a value just outside it is refused by name.
    #[test]
    fn every_key_has_an_interval_that_is_enforced() {
        let json = serde_json::to_value(p()).unwrap();
        let mut fields: Vec<String> = json
            .as_object()
            .unwrap()
            .keys()
            .map(|k| format!("jump_start.{k}"))
            .collect();
        let mut declared: Vec<String> = p().bounds().iter().map(|b| b.key.to_string()).collect();
        fields.sort();
        declared.sort();
        assert_eq!(declared, fields);
        for b in p().bounds() {
            // NaN has no JSON form.
            for v in b.just_outside().into_iter().filter(|v| !v.is_nan()) {
                let mut j = json.clone();
                let field = b.key.strip_prefix("jump_start.").unwrap();
                j[field] = if b.integer {
                    serde_json::json!(v as i64)
                } else {
                    serde_json::json!(v)
                };
                let edited = serde_json::from_value::<JumpStartParams>(j).unwrap();
                let e = JumpStart::new(edited).unwrap_err().to_string();
                assert!(
                    e.contains(&format!("{} = ", b.key)) && e.contains("must be in"),
                    "{e}"
                );
            }
        }
    }
}
