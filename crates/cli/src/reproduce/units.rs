//! Running one unit: a deployment episode, or a training run with its frozen evaluations on the
//! held-out test maps, checkpointed under `partial/` and resumed exactly.
use super::*;

/// Tag of the held-out test maps: test map j is world `world_seed(TEST_STREAM, j)` for every
/// seed and method, and never a training world (checked).
pub(super) const TEST_STREAM: u64 = 0x7E5_75E7;

/// World seed of held-out test map `j`.
pub fn test_world(j: u64) -> u64 {
    episode::world_seed(TEST_STREAM, j)
}

/// The frozen evaluation of Tables IV–VI: `agent` (None: the advisor-only policy) of a unit of
/// `method` and run seed `seed` flown, without learning, on the first `test_maps` held-out test
/// maps (their worlds disjoint from every training world), one record per map; `tick` after each.
#[allow(clippy::too_many_arguments)]
pub fn frozen_evaluation(
    params: &Params,
    method: Method,
    space: ActionSpace,
    seed: u64,
    mut agent: Option<&mut sarcoach_learn::Agent>,
    test_maps: u64,
    hash: &str,
    mut tick: impl FnMut(),
) -> Result<Vec<EpisodeRecord>> {
    let mut out = Vec::new();
    for j in 0..test_maps {
        let ws = test_world(j);
        let e = match agent.as_deref_mut() {
            None => episode::run_episode(
                params,
                method
                    .fixed_policy(space)
                    .context("a method with neither a learner nor a fixed policy")?,
                ws,
            )?,
            Some(a) => episode::run_episode(
                params,
                Policy::Frozen {
                    agent: a,
                    seed: episode::eval_seed(seed, j),
                },
                ws,
            )?,
        };
        out.push(EpisodeRecord::new(
            params, method, space, seed, j, ws, &e, hash,
        ));
        tick();
    }
    Ok(out)
}

/// Where and how often training units checkpoint, and the flag that stops them.
pub(super) struct Partial<'a> {
    /// `<out>/partial`.
    pub(super) dir: PathBuf,
    /// Episodes between checkpoints (0: never).
    pub(super) every: u64,
    /// Set by SIGINT/SIGTERM: a training unit checkpoints at the next episode and stops.
    pub(super) stop: &'a AtomicBool,
    /// `<out>/policies`: each learner's weights at each of its evaluations.
    pub(super) policies: PathBuf,
}

/// The progress of a training unit at a checkpoint (its learner is saved beside it).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub(super) struct Progress {
    pub(super) key: String,
    pub(super) params_hash: String,
    pub(super) episodes_done: u64,
    pub(super) curve: Vec<TrainEpisode>,
    pub(super) updates: u64,
    pub(super) evaluations: Vec<Evaluation>,
}

/// The unit stopped at a checkpoint because a stop was asked for.
#[derive(Debug)]
pub(super) struct Interrupted;

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("interrupted; its progress is saved")
    }
}

impl std::error::Error for Interrupted {}

impl Partial<'_> {
    pub(super) fn unit_dir(&self, key: &str) -> PathBuf {
        self.dir.join(format!("{:016x}", fnv(key)))
    }

    /// Progress and learner of `key` saved by an earlier run with these parameters.
    pub(super) fn load(
        &self,
        key: &str,
        hash: &str,
        agent: &mut Option<sarcoach_learn::Agent>,
        method: Method,
    ) -> Result<Option<Progress>> {
        let dir = self.unit_dir(key);
        let file = dir.join("progress.json");
        if !file.exists() {
            return Ok(None);
        }
        let text = std::fs::read_to_string(&file)
            .with_context(|| format!("reading {}", file.display()))?;
        let p: Progress = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a training checkpoint", file.display()))?;
        if p.key != key || p.params_hash != hash {
            bail!(
                "{} belongs to `{}` with params {}, not `{key}` with {hash}; remove it",
                file.display(),
                p.key,
                p.params_hash
            );
        }
        if let Some(a) = agent.as_mut() {
            crate::train::load(&dir.join("learner"), a, method)?;
        }
        Ok(Some(p))
    }

    /// Saves `progress` and the learner; a new checkpoint replaces the old one only once whole.
    pub(super) fn save(
        &self,
        p: &Progress,
        agent: &Option<sarcoach_learn::Agent>,
        method: Method,
        seed: u64,
        params: &Params,
    ) -> Result<()> {
        let dir = self.unit_dir(&p.key);
        let tmp = dir.with_extension("tmp");
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).with_context(|| format!("removing {}", tmp.display()))?;
        }
        std::fs::create_dir_all(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
        if let Some(a) = agent {
            crate::train::save(
                &tmp.join("learner"),
                a,
                method,
                seed,
                p.episodes_done,
                params,
            )?;
        }
        std::fs::write(tmp.join("progress.json"), serde_json::to_string(p)? + "\n")
            .with_context(|| format!("writing {}", tmp.display()))?;
        self.remove(&p.key)?;
        std::fs::rename(&tmp, &dir)
            .with_context(|| format!("renaming {} to {}", tmp.display(), dir.display()))?;
        Ok(())
    }

    /// Writes the learner of unit `key` as evaluated by `e` to `<policies>/<key>/after<N>/`:
    /// weights and optimiser state without the replay buffer ([`crate::train::save_policy`]) and
    /// `evaluation.json`, what the frozen evaluation measured. Reading the agent changes nothing.
    pub(super) fn export(
        &self,
        key: &str,
        agent: &sarcoach_learn::Agent,
        method: Method,
        seed: u64,
        params: &Params,
        e: &Evaluation,
    ) -> Result<()> {
        let dir = self
            .policies
            .join(key)
            .join(format!("after{}", e.after_episodes));
        crate::train::save_policy(&dir, agent, method, seed, e.after_episodes, params)?;
        // One seed: each rate is that seed's count over its maps, the return its mean.
        let row = crate::summary::summarize(&e.episodes);
        let rate = |o: Outcome| {
            Outcome::ALL
                .iter()
                .position(|&k| k == o)
                .map_or(f64::NAN, |k| row.rates[k].mean)
        };
        let summary = serde_json::json!({
            "unit": key,
            "after_episodes": e.after_episodes,
            "test_maps": e.episodes.len(),
            "success": rate(Outcome::Success),
            "collision": rate(Outcome::Collision),
            "battery": rate(Outcome::BatteryDepleted),
            "timeout": rate(Outcome::Timeout),
            "mean_return": row.ret.mean,
        });
        crate::sweep::write_json(&dir.join("evaluation.json"), &summary)
    }

    /// Drops the checkpoint of `key` (its record is written).
    pub(super) fn remove(&self, key: &str) -> Result<()> {
        let dir = self.unit_dir(key);
        if dir.exists() {
            std::fs::remove_dir_all(&dir).with_context(|| format!("removing {}", dir.display()))?;
        }
        Ok(())
    }
}

pub(super) fn run_unit(
    base: &Params,
    u: &Unit,
    hash: &str,
    bar: &ProgressBar,
    partial: &Partial<'_>,
) -> Result<Record> {
    let key = u.key();
    match &u.work {
        Work::Deploy { scenario, map } => {
            let p = scenario.params(base)?;
            let space = u.method.space(ActionSpace::Continuous);
            let e = episode::deploy(&p, u.method, space, u.seed, *map)?;
            let episode = EpisodeRecord::new(
                &p,
                u.method,
                space,
                u.seed,
                *map,
                episode::world_seed(u.seed, *map),
                &e,
                hash,
            );
            bar.inc(1);
            Ok(Record::Deploy {
                key,
                group: u.group,
                episode,
            })
        }
        Work::Train {
            train,
            eval,
            episodes,
            eval_after,
            test_maps,
            space,
        } => {
            let (pt, pe) = (train.params(base)?, eval.params(base)?);
            let space = u.method.space(*space);
            let train_worlds: HashSet<u64> = (0..*episodes)
                .map(|i| episode::world_seed(u.seed, i))
                .collect();
            if let Some(j) = (0..*test_maps).find(|&j| train_worlds.contains(&test_world(j))) {
                bail!(
                    "test map {j} coincides with a training world of seed {}",
                    u.seed
                );
            }
            let mut agent = episode::new_agent(
                &pt.common,
                &pt.learner,
                u.method,
                episode::training_agent_seed(u.seed),
            )?;
            let mut curve = Vec::with_capacity(*episodes as usize);
            let mut evaluations = Vec::new();
            let evaluate =
                |agent: &mut Option<sarcoach_learn::Agent>, after: u64| -> Result<Evaluation> {
                    let episodes = frozen_evaluation(
                        &pe,
                        u.method,
                        space,
                        u.seed,
                        agent.as_mut(),
                        *test_maps,
                        hash,
                        || bar.inc(1),
                    )?;
                    Ok(Evaluation {
                        after_episodes: after,
                        episodes,
                    })
                };
            let mut updates = 0;
            let mut first = 0;
            if let Some(p) = partial.load(&key, hash, &mut agent, u.method)? {
                bar.inc(p.episodes_done + p.evaluations.len() as u64 * test_maps);
                (first, curve, updates, evaluations) =
                    (p.episodes_done, p.curve, p.updates, p.evaluations);
            }
            // The advisor-only row: nothing learns, so no training episodes; the evaluations only.
            let first = if agent.is_none() {
                for &after in eval_after {
                    evaluations.push(evaluate(&mut agent, after)?);
                }
                *episodes
            } else {
                first
            };
            for i in first..*episodes {
                let a = agent
                    .as_mut()
                    .context("a training unit without a learner")?;
                let e = episode::train_episode(&pt, a, u.seed, i)?;
                updates += e.episode.updates;
                curve.push(TrainEpisode::from(&e.episode));
                bar.inc(1);
                if eval_after.contains(&(i + 1)) {
                    let e = evaluate(&mut agent, i + 1)?;
                    if let Some(a) = &agent {
                        partial.export(&key, a, u.method, u.seed, &pt, &e)?;
                    }
                    evaluations.push(e);
                }
                let done = i + 1;
                let stopping = partial.stop.load(Ordering::SeqCst);
                if done < *episodes
                    && (stopping || (partial.every > 0 && done % partial.every == 0))
                {
                    let p = Progress {
                        key: key.clone(),
                        params_hash: hash.into(),
                        episodes_done: done,
                        curve: curve.clone(),
                        updates,
                        evaluations: evaluations.clone(),
                    };
                    partial.save(&p, &agent, u.method, u.seed, &pt)?;
                    if stopping {
                        return Err(Interrupted.into());
                    }
                }
            }
            Ok(Record::Train {
                key,
                group: u.group,
                method: u.method,
                seed: u.seed,
                train: *train,
                eval: *eval,
                curve,
                updates,
                evaluations,
                params_hash: hash.into(),
            })
        }
    }
}
