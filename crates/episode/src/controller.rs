//! The episode controller: everything that happens between "here is the step" and "here is the
//! action" for the policy of a run, whoever steps the world. The in-process loop
//! ([`crate::episode::run_episode`]), `sarcoach train`, the limited-pretraining units and the
//! learner node all drive it, so the pending transition, the learning call, the action counts,
//! the update count, the path and the episode record exist once.
//!
//! A driver calls, per step it holds: [`Controller::begin`] at an episode's first step (or a step
//! joined mid-episode), [`Controller::follow`] when the step follows the one the controller
//! decided last (with the reward and `terminated` the mission gave the transition), or
//! [`Controller::skip`] when steps were taken without it; then [`Controller::decide`] for the
//! action, or [`Controller::end`] when the step ended the episode. [`Controller::place`] says
//! which of the three a step is.

use crate::episode::{ActionCounts, observe};
use crate::threaded::{Threaded, Transition, Work};
use anyhow::{Context, Result};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sarcoach_advisor::{Advice, AdviceReader, ReplayMeta};
use sarcoach_core::{Action, ActionSpace, CommonParams, Point2};
use sarcoach_learn::{Agent, Decision, Guide, LearnerParams};
use sarcoach_sim::planner::Planner;
use sarcoach_sim::{Grid, Observation, Outcome};

/// The policy of a run.
pub enum Policy<'a> {
    /// The advisor-only baseline in this action space.
    Advisor(ActionSpace),
    /// The full-map planner (`sarcoach_sim::planner`): the task's ceiling, in-process only, where
    /// the world is known ([`Controller::set_world`]).
    Planner,
    /// A learner; `explore`: ε-greedy / stochastic sampling; it learns from every executed
    /// transition (as far as its `learning` flag lets it).
    Learner {
        /// The learner.
        agent: &'a mut Agent,
        /// Exploration on.
        explore: bool,
    },
    /// A frozen learner (design E1): greedy, no updates, its eq. (10) draws from a generator
    /// seeded with `seed`, so the learner itself is left untouched. One episode's policy: the
    /// generator is seeded once, when the controller is made.
    Frozen {
        /// The learner.
        agent: &'a Agent,
        /// Seed of the episode's arbitration generator ([`crate::episode::eval_seed`]).
        seed: u64,
    },
    /// A learner on its own thread (realtime, docs/design.md §G6): `actor` acts with the newest
    /// snapshot of `learner`, which learns from the transitions sent to it.
    Threaded {
        /// The acting copy.
        actor: &'a mut Agent,
        /// The learning thread.
        learner: &'a mut Threaded,
        /// Exploration on.
        explore: bool,
    },
}

/// One episode as the controller saw it: what the harness, `sarcoach train` and the learner node
/// all report (the harness adds what only the simulator knows, [`crate::episode::EpisodeResult`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Episode {
    /// Outcome.
    pub outcome: Outcome,
    /// Steps.
    pub steps: u32,
    /// Undiscounted return (as the mission summed it).
    pub ret: f64,
    /// Gradient steps taken during the episode.
    pub updates: u64,
    /// How the executed actions relate to the advice.
    pub actions: ActionCounts,
    /// Vehicle positions, the first step held included.
    pub path: Vec<Point2<f64>>,
    /// Target positions (moving target), as observed.
    pub target_path: Vec<Point2<f64>>,
}

/// Where a step stands to the last step the controller held.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Place {
    /// The next step of the same episode: a transition.
    Next,
    /// A later step of the same episode: steps were taken without the controller.
    Later,
    /// Another episode, an earlier step, or nothing held: a (re)start.
    Other,
}

/// What was decided at the step held, until the next step says how it went.
struct Pending {
    decision: Decision,
    meta: ReplayMeta,
}

/// The episode controller (see the module docs).
pub struct Controller<'a> {
    common: &'a CommonParams,
    learner: &'a LearnerParams,
    reader: AdviceReader,
    policy: Policy<'a>,
    frozen_rng: Option<ChaCha8Rng>,
    planner: Option<Planner>,
    /// Jump-start hand-over: the advisor flies the steps before this one (0: none).
    guide_steps: u32,
    /// (episode, step) of the step held.
    at: Option<(u64, u32)>,
    /// Observation vector of the step held, and scratch for the next one.
    o: Vec<f32>,
    o2: Vec<f32>,
    pending: Option<Pending>,
    actions: ActionCounts,
    path: Vec<Point2<f64>>,
    target_path: Vec<Point2<f64>>,
    updates0: u64,
}

impl<'a> Controller<'a> {
    /// A controller of `policy`: the observation from `/**` and `learner` (§L1); the advice read
    /// with `/**` alone (it carries the rest, §A8).
    pub fn new(common: &'a CommonParams, learner: &'a LearnerParams, policy: Policy<'a>) -> Self {
        let frozen_rng = match &policy {
            Policy::Frozen { seed, .. } => Some(ChaCha8Rng::seed_from_u64(*seed)),
            _ => None,
        };
        let reader = AdviceReader::new(common);
        Controller {
            common,
            learner,
            reader,
            policy,
            frozen_rng,
            planner: None,
            guide_steps: 0,
            at: None,
            o: Vec::new(),
            o2: Vec::new(),
            pending: None,
            actions: ActionCounts::default(),
            path: Vec::new(),
            target_path: Vec::new(),
            updates0: 0,
        }
    }

    /// The learner's gradient steps so far (the learning thread's as of its last snapshot
    /// applied; 0 for the advisor and a frozen learner).
    pub fn updates(&self) -> u64 {
        match &self.policy {
            Policy::Learner { agent, .. } => agent.updates(),
            Policy::Threaded { learner, .. } => learner.updates(),
            Policy::Advisor(_) | Policy::Planner | Policy::Frozen { .. } => 0,
        }
    }

    /// (episode, step) of the step held, if any.
    pub fn held(&self) -> Option<(u64, u32)> {
        self.at
    }

    /// Where step `step` of episode `episode` stands to the step held.
    pub fn place(&self, episode: u64, step: u32) -> Place {
        match self.at {
            Some((e, s)) if e == episode && s + 1 == step => Place::Next,
            Some((e, s)) if e == episode && s < step => Place::Later,
            _ => Place::Other,
        }
    }

    /// The world of the episode about to begin, for the planner (which knows the map); nothing
    /// for every other policy.
    pub fn set_world(&mut self, grid: &Grid) {
        if matches!(self.policy, Policy::Planner) {
            self.planner = Some(Planner::new(
                grid,
                &self.common.uav,
                self.learner.arbitration.safe_turn_step_deg.to_radians(),
            ));
        }
    }

    /// The jump-start hand-over of the episodes to come (docs/design.md §L9): a learner's steps
    /// before step `h` execute the advisor-only policy's action, and the learner learns from
    /// them as from its own.
    pub fn set_guide_steps(&mut self, h: u32) {
        self.guide_steps = h;
    }

    /// Holds `obs`, step `obs.step` of episode `episode`, as the start of an episode: a new path,
    /// action counts and update count; whatever was pending is dropped.
    pub fn begin(&mut self, episode: u64, obs: &Observation) {
        self.at = Some((episode, obs.step));
        self.pending = None;
        self.actions = ActionCounts::default();
        self.path = vec![obs.measurement.position];
        self.target_path = obs.target.into_iter().collect();
        self.updates0 = self.updates();
        observe(obs, self.common, self.learner, &mut self.o);
    }

    /// Holds `obs`, the step after the one held: the pending decision led to it with `reward`
    /// and `terminated`. It is learned from only if `executed` (the vehicle executed that
    /// decision, not a hold or another command).
    pub fn follow(
        &mut self,
        obs: &Observation,
        reward: f64,
        terminated: bool,
        executed: bool,
    ) -> Result<()> {
        self.advance(obs);
        observe(obs, self.common, self.learner, &mut self.o2);
        if let (Some(p), true) = (self.pending.take(), executed) {
            match &mut self.policy {
                Policy::Learner { agent, .. } => {
                    agent
                        .observe(&self.o, &p.decision, reward, &self.o2, terminated, p.meta)
                        .with_context(|| format!("learning at step {}", obs.step))?;
                }
                Policy::Threaded { learner, .. } => {
                    let t = Transition {
                        obs: self.o.clone(),
                        decision: p.decision,
                        reward,
                        next_obs: self.o2.clone(),
                        terminated,
                        meta: p.meta,
                    };
                    learner.send(Work::Step(Box::new(t)))?;
                }
                Policy::Advisor(_) | Policy::Planner | Policy::Frozen { .. } => {}
            }
        }
        std::mem::swap(&mut self.o, &mut self.o2);
        Ok(())
    }

    /// Holds `obs`, a later step of the episode held, reached without the controller: no
    /// transition to learn from; the path goes on.
    pub fn skip(&mut self, obs: &Observation) {
        self.advance(obs);
        self.pending = None;
        observe(obs, self.common, self.learner, &mut self.o);
    }

    fn advance(&mut self, obs: &Observation) {
        if let Some((_, s)) = &mut self.at {
            *s = obs.step;
        }
        self.path.push(obs.measurement.position);
        self.target_path.extend(obs.target);
    }

    /// The action at the step held, `obs`, under `advice` (all the advisor-only policy, the
    /// continuous avoided-set test and the replay metadata need: it is self-sufficient, §A8).
    pub fn decide(&mut self, obs: &Observation, advice: &Advice) -> Result<Action> {
        let measurement = &obs.measurement;
        let reader = &self.reader;
        let guide = Guide {
            advice,
            reader,
            measurement,
        };
        let (action, decision) = match &mut self.policy {
            Policy::Advisor(space) => (reader.act(advice, measurement, *space), None),
            Policy::Planner => {
                let planner = self
                    .planner
                    .as_mut()
                    .context("the planner flies only where the world is known (in-process)")?;
                (
                    Action::Continuous(planner.act(measurement, &obs.task_view())),
                    None,
                )
            }
            Policy::Learner { agent, .. } if obs.step < self.guide_steps => {
                let space = if agent.spec().algorithm == sarcoach_learn::Algorithm::Dqn {
                    ActionSpace::Discrete
                } else {
                    ActionSpace::Continuous
                };
                let d = agent.adopt(reader.act(advice, measurement, space))?;
                (d.action, Some(d))
            }
            Policy::Learner { agent, explore } => {
                let d = agent.act(&self.o, Some(guide), *explore)?;
                (d.action, Some(d))
            }
            Policy::Frozen { agent, .. } => {
                let rng = self
                    .frozen_rng
                    .as_mut()
                    .context("a frozen policy without its generator")?;
                let d = agent.act_frozen(&self.o, Some(guide), rng)?;
                (d.action, Some(d))
            }
            Policy::Threaded {
                actor,
                learner,
                explore,
            } => {
                learner.refresh(actor)?;
                let d = actor.act(&self.o, Some(guide), *explore)?;
                (d.action, Some(d))
            }
        };
        let meta = reader.metadata(advice, measurement, &action);
        self.actions
            .count(decision.as_ref().and_then(|d| d.component), &meta);
        let learns = matches!(
            self.policy,
            Policy::Learner { .. } | Policy::Threaded { .. }
        );
        self.pending = decision
            .filter(|_| learns)
            .map(|decision| Pending { decision, meta });
        Ok(action)
    }

    /// Saves the learner as after `episodes` episodes with `save` (on the learning thread for
    /// [`Policy::Threaded`], once the transitions sent before are learned; nothing to save for the
    /// advisor or a frozen learner).
    pub fn checkpoint(
        &mut self,
        episodes: u64,
        save: impl FnOnce(&Agent, u64) -> Result<()>,
    ) -> Result<()> {
        match &self.policy {
            Policy::Learner { agent, .. } => save(agent, episodes),
            Policy::Threaded { learner, .. } => learner.send(Work::Save(episodes)),
            Policy::Advisor(_) | Policy::Planner | Policy::Frozen { .. } => Ok(()),
        }
    }

    /// The episode held ended at its last step with `outcome`, and the mission summed its return
    /// to `ret`: its record. The controller then holds nothing until the next
    /// [`Controller::begin`].
    pub fn end(&mut self, outcome: Outcome, ret: f64) -> Episode {
        let steps = self.at.take().map_or(0, |(_, s)| s);
        self.pending = None;
        Episode {
            outcome,
            steps,
            ret,
            updates: self.updates() - self.updates0,
            actions: std::mem::take(&mut self.actions),
            path: std::mem::take(&mut self.path),
            target_path: std::mem::take(&mut self.target_path),
        }
    }
}
