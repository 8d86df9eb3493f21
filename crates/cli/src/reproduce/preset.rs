//! Presets, scenarios, groups and the units of a sweep (one episode or one training run each).
use super::*;

/// Count presets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum PresetName {
    /// The paper's counts (§IV-C): hundreds of core-hours; shard it.
    Paper,
    /// Scaled counts for one 2-core machine in under an hour.
    Quick,
    /// A few seconds: every method in every regime, for CI.
    Smoke,
}

/// The counts of one preset.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Preset {
    /// Name.
    pub name: PresetName,
    /// Seeds of the no-pretraining regime.
    pub deploy_seeds: u64,
    /// Maps per seed and configuration (N_maps).
    pub deploy_maps: u64,
    /// Seeds of the training regimes.
    pub train_seeds: u64,
    /// Limited-pretraining budgets, episodes (evaluated after each).
    pub limited_budgets: Vec<u64>,
    /// Held-out test maps (N_test).
    pub test_maps: u64,
    /// Training episodes of the generalization regime.
    pub generalization_episodes: u64,
    /// A training unit saves its learner and progress every this many episodes (0: never), so
    /// that a killed sweep resumes inside the unit.
    pub checkpoint_every: u64,
    /// What else the preset changes, in words (recorded with the results).
    pub notes: &'static str,
}

impl Preset {
    /// The counts of `name`.
    pub fn of(name: PresetName) -> Preset {
        match name {
            PresetName::Paper => Preset {
                name,
                deploy_seeds: 5,
                deploy_maps: 50,
                train_seeds: 5,
                limited_budgets: vec![1000, 2000],
                test_maps: 200,
                generalization_episodes: 5000,
                checkpoint_every: 100,
                notes: "the paper's counts (§IV-C)",
            },
            PresetName::Quick => Preset {
                name,
                deploy_seeds: 5,
                deploy_maps: 10,
                train_seeds: 3,
                limited_budgets: vec![20, 40],
                test_maps: 20,
                generalization_episodes: 60,
                checkpoint_every: 0,
                notes: "no-pretraining 5 seeds × 10 maps (paper 5 × 50); training budgets 20/40 \
                        (paper 1000/2000) and 60 (paper 5000) episodes, 3 seeds (paper 5), 20 test maps (paper 200); \
                        networks, batch and every other parameter as shipped",
            },
            PresetName::Smoke => Preset {
                name,
                deploy_seeds: 1,
                deploy_maps: 1,
                train_seeds: 1,
                limited_budgets: vec![1, 2],
                test_maps: 1,
                generalization_episodes: 2,
                checkpoint_every: 0,
                notes: "CI smoke run: 16-unit networks, batch 8, learning from step 4, T_max = 60",
            },
        }
    }

    /// Parameter changes of the preset (only the smoke preset has any).
    pub(super) fn adjust(&self, p: &mut Params) {
        if self.name == PresetName::Smoke {
            p.learner.network.hidden_units = 16;
            p.learner.training.batch_size = 8;
            p.learner.dqn.schedule.learning_starts = 4;
            p.learner.sac.schedule.learning_starts = 4;
            p.common.mission.max_steps = 60;
        }
    }
}

/// The scenario of an episode: mission, ρ, K, v_tar.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Scenario {
    /// Mission.
    pub task: Task,
    /// ρ.
    pub density: f64,
    /// K.
    pub num_goals: usize,
    /// v_tar.
    pub target_speed_mps: f64,
}

impl Scenario {
    pub(super) fn label(&self) -> String {
        match self.task {
            Task::MultiGoal => format!("multi-goal-rho{}-K{}", self.density, self.num_goals),
            Task::MovingTarget => format!(
                "moving-target-rho{}-v{}",
                self.density, self.target_speed_mps
            ),
        }
    }

    pub(super) fn params(&self, base: &Params) -> Result<Params> {
        let mut p = base.clone();
        p.simulator.scenario.task = self.task;
        p.simulator.world.obstacle_density = self.density;
        p.simulator.scenario.num_goals = self.num_goals;
        p.simulator.scenario.target_speed_mps = self.target_speed_mps;
        p.validate()
            .with_context(|| format!("scenario {}", self.label()))?;
        Ok(p)
    }
}

/// Groups of units and the tables and figures they feed.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum Group {
    /// No-pretraining, multi-goal, by density: Fig. 1.
    DeployMultiGoal,
    /// No-pretraining, moving target, by target speed: Tables II and III.
    DeployMovingTarget,
    /// Limited pretraining, multi-goal: Table IV.
    LimitedMultiGoal,
    /// Limited pretraining, moving target: Table V.
    LimitedMovingTarget,
    /// Train 5000, test shifted: Table VI and Fig. 2.
    Generalization,
}

/// Every group.
pub(super) const ALL_GROUPS: [Group; 5] = [
    Group::DeployMultiGoal,
    Group::DeployMovingTarget,
    Group::LimitedMultiGoal,
    Group::LimitedMovingTarget,
    Group::Generalization,
];

/// Output names `--only` accepts (besides `all`).
pub(super) const OUTPUTS: [(&str, Group); 7] = [
    ("fig1", Group::DeployMultiGoal),
    ("table2", Group::DeployMovingTarget),
    ("table3", Group::DeployMovingTarget),
    ("table4", Group::LimitedMultiGoal),
    ("table5", Group::LimitedMovingTarget),
    ("table6", Group::Generalization),
    ("fig2", Group::Generalization),
];

#[derive(Debug, Clone, PartialEq)]
pub(super) enum Work {
    Deploy {
        scenario: Scenario,
        map: u64,
    },
    /// `space`: the action space of an advisor-only row (the learners' is fixed by the method).
    Train {
        train: Scenario,
        eval: Scenario,
        episodes: u64,
        eval_after: Vec<u64>,
        test_maps: u64,
        space: ActionSpace,
    },
}

#[derive(Debug, Clone)]
pub(super) struct Unit {
    pub(super) group: Group,
    pub(super) method: Method,
    pub(super) seed: u64,
    pub(super) work: Work,
}

impl Unit {
    pub(super) fn key(&self) -> String {
        let g = serde_json::to_value(self.group)
            .ok()
            .and_then(|v| v.as_str().map(String::from))
            .unwrap_or_default();
        match &self.work {
            Work::Deploy { scenario, map } => format!(
                "{g}/{}/{}/seed{}/map{map}",
                scenario.label(),
                self.method.name(),
                self.seed
            ),
            Work::Train {
                train,
                eval,
                episodes,
                ..
            } => {
                format!(
                    "{g}/{}-to-{}/{}/seed{}/train{episodes}",
                    train.label(),
                    eval.label(),
                    self.method.name(),
                    self.seed
                )
            }
        }
    }

    /// The scenario it is judged in (a training unit's test scenario).
    pub(super) fn scenario(&self) -> Scenario {
        match &self.work {
            Work::Deploy { scenario, .. } => *scenario,
            Work::Train { eval, .. } => *eval,
        }
    }

    /// Relative cost for the progress bar (episodes run).
    pub(super) fn weight(&self) -> u64 {
        match &self.work {
            Work::Deploy { .. } => 1,
            // The advisor-only policy trains nothing: only its evaluations run.
            Work::Train {
                episodes,
                eval_after,
                test_maps,
                ..
            } => {
                (if self.method.spec().is_none() {
                    0
                } else {
                    *episodes
                }) + eval_after.len() as u64 * test_maps
            }
        }
    }
}

pub(super) fn groups(only: &[String]) -> Result<HashSet<Group>> {
    let mut g = HashSet::new();
    for o in only {
        let o = o.trim();
        if o == "all" {
            g.extend(ALL_GROUPS);
            continue;
        }
        match OUTPUTS.iter().find(|(n, _)| *n == o) {
            Some((_, x)) => {
                g.insert(*x);
            }
            None => bail!(
                "--only: unknown output `{o}` (expected all, {})",
                OUTPUTS.map(|(n, _)| n).join(", ")
            ),
        }
    }
    Ok(g)
}

pub(super) fn parse_shard(s: &str) -> Result<(u64, u64)> {
    let err = || anyhow::anyhow!("--shard {s}: expected i/n with 0 <= i < n, e.g. 0/8");
    let (i, n) = s.split_once('/').ok_or_else(err)?;
    let (i, n): (u64, u64) = (
        i.trim().parse().map_err(|_| err())?,
        n.trim().parse().map_err(|_| err())?,
    );
    if n == 0 || i >= n {
        return Err(err());
    }
    Ok((i, n))
}

pub(super) fn fnv(s: &str) -> u64 {
    crate::fnv1a(s.bytes())
}

pub(super) fn multi(density: f64, num_goals: usize) -> Scenario {
    Scenario {
        task: Task::MultiGoal,
        density,
        num_goals,
        target_speed_mps: 0.0,
    }
}

pub(super) fn moving(density: f64, v: f64) -> Scenario {
    Scenario {
        task: Task::MovingTarget,
        density,
        num_goals: 0,
        target_speed_mps: v,
    }
}

/// The scenarios of §IV (the unused K or v_tar is taken from the shipped params).
pub(super) fn complete(s: Scenario, base: &Params) -> Scenario {
    match s.task {
        Task::MultiGoal => Scenario {
            target_speed_mps: base.simulator.scenario.target_speed_mps,
            ..s
        },
        Task::MovingTarget => Scenario {
            num_goals: base.simulator.scenario.num_goals,
            ..s
        },
    }
}

pub(super) fn units(preset: &Preset, wanted: &HashSet<Group>, base: &Params) -> Vec<Unit> {
    let mut out = Vec::new();
    let deploy = |out: &mut Vec<Unit>, group, scenario: Scenario, methods: &[Method]| {
        for &method in methods {
            for seed in 0..preset.deploy_seeds {
                for map in 0..preset.deploy_maps {
                    out.push(Unit {
                        group,
                        method,
                        seed,
                        work: Work::Deploy {
                            scenario: complete(scenario, base),
                            map,
                        },
                    });
                }
            }
        }
    };
    // Every learner of a table, then the advisor-only policy beside them (the frozen H-policies
    // keep its arbitration, design L2) and the full-map planner (the task's ceiling, design D12):
    // deterministic and flown on the same test maps whatever the seed, so one seed of each, and
    // nothing to train.
    let train = |out: &mut Vec<Unit>,
                 group,
                 tr: Scenario,
                 ev: Scenario,
                 episodes: u64,
                 eval_after: Vec<u64>,
                 methods: &[Method],
                 advisor: ActionSpace| {
        for &method in methods.iter().chain([&AdvisorOnly, &Planner]) {
            let seeds = if method.spec().is_none() {
                1
            } else {
                preset.train_seeds
            };
            for seed in 0..seeds {
                let space = method.space(advisor);
                let work = Work::Train {
                    train: complete(tr, base),
                    eval: complete(ev, base),
                    episodes,
                    eval_after: eval_after.clone(),
                    test_maps: preset.test_maps,
                    space,
                };
                out.push(Unit {
                    group,
                    method,
                    seed,
                    work,
                });
            }
        }
    };
    use Method::*;
    if wanted.contains(&Group::Generalization) {
        let n = preset.generalization_episodes;
        train(
            &mut out,
            Group::Generalization,
            multi(0.2, 2),
            multi(0.3, 3),
            n,
            vec![n],
            &[Dqn, Hdqn, Sac, Hsac],
            ActionSpace::Continuous,
        );
        train(
            &mut out,
            Group::Generalization,
            moving(0.2, 2.0),
            moving(0.3, 3.0),
            n,
            vec![n],
            &[Sac, Hsac, HsacNoMaer],
            ActionSpace::Continuous,
        );
    }
    let last = preset.limited_budgets.iter().copied().max().unwrap_or(0);
    if wanted.contains(&Group::LimitedMultiGoal) {
        train(
            &mut out,
            Group::LimitedMultiGoal,
            multi(0.2, 3),
            multi(0.2, 3),
            last,
            preset.limited_budgets.clone(),
            &[Dqn, Hdqn],
            ActionSpace::Discrete,
        );
    }
    if wanted.contains(&Group::LimitedMovingTarget) {
        train(
            &mut out,
            Group::LimitedMovingTarget,
            moving(0.2, 2.0),
            moving(0.2, 2.0),
            last,
            preset.limited_budgets.clone(),
            &[Sac, Hsac],
            ActionSpace::Continuous,
        );
    }
    if wanted.contains(&Group::DeployMultiGoal) {
        for rho in [0.1, 0.2, 0.3] {
            deploy(
                &mut out,
                Group::DeployMultiGoal,
                multi(rho, 3),
                &[Dqn, Hdqn, Sac, Hsac, AdvisorOnly, Planner],
            );
        }
    }
    if wanted.contains(&Group::DeployMovingTarget) {
        deploy(
            &mut out,
            Group::DeployMovingTarget,
            moving(0.2, 2.0),
            &[Sac, Hsac, AdvisorOnly, HsacNoMaer, Planner],
        );
        for v in [1.0, 3.0] {
            deploy(
                &mut out,
                Group::DeployMovingTarget,
                moving(0.2, v),
                &[Sac, Hsac, Planner],
            );
        }
    }
    out
}
