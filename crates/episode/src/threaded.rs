//! Learning on its own thread (docs/design.md §G6), for the realtime learner node: it acts with
//! a copy of the learner whose acting network is refreshed from the learner's snapshot after every
//! update, so an update never holds a command back. The node sends each executed transition and
//! each checkpoint request; the thread learns and saves.

use anyhow::Result;
use sarcoach_advisor::ReplayMeta;
use sarcoach_learn::{Agent, Decision, PolicySnapshot};
use std::sync::mpsc;

/// One executed transition (s_t, a_t, r_t, s_{t+1}, terminated) with its replay metadata.
#[derive(Debug)]
pub struct Transition {
    /// Observation vector of s_t.
    pub obs: Vec<f32>,
    /// What was decided at s_t.
    pub decision: Decision,
    /// r_t.
    pub reward: f64,
    /// Observation vector of s_{t+1}.
    pub next_obs: Vec<f32>,
    /// A true terminal state.
    pub terminated: bool,
    /// Replay metadata of s_t (§III-E).
    pub meta: ReplayMeta,
}

/// Work for the learning thread.
#[derive(Debug)]
pub enum Work {
    /// Learn from one transition.
    Step(Box<Transition>),
    /// Save a checkpoint, this many episodes done.
    Save(u64),
}

/// The learning thread and the snapshots it sends back.
pub struct Threaded {
    tx: Option<mpsc::Sender<Work>>,
    snapshots: mpsc::Receiver<(PolicySnapshot, u64)>,
    handle: std::thread::JoinHandle<Result<Agent>>,
    updates: u64,
}

impl Threaded {
    /// Starts `learner` on a thread named `learning`; `save(learner, episodes)` runs there for
    /// each [`Work::Save`].
    pub fn spawn(
        learner: Agent,
        mut save: impl FnMut(&Agent, u64) -> Result<()> + Send + 'static,
    ) -> Result<Self> {
        let updates = learner.updates();
        let (tx, rx) = mpsc::channel::<Work>();
        let (snap_tx, snapshots) = mpsc::channel();
        let handle = std::thread::Builder::new().name("learning".into()).spawn(
            move || -> Result<Agent> {
                let mut learner = learner;
                for w in rx {
                    match w {
                        Work::Step(t) => {
                            let before = learner.updates();
                            learner.observe(
                                &t.obs,
                                &t.decision,
                                t.reward,
                                &t.next_obs,
                                t.terminated,
                                t.meta,
                            )?;
                            if learner.updates() != before
                                && snap_tx
                                    .send((learner.snapshot(), learner.updates()))
                                    .is_err()
                            {
                                break;
                            }
                        }
                        Work::Save(n) => save(&learner, n)?,
                    }
                }
                Ok(learner)
            },
        )?;
        Ok(Threaded {
            tx: Some(tx),
            snapshots,
            handle,
            updates,
        })
    }

    /// Queues work (an error once the thread has stopped, e.g. on a failed update).
    pub fn send(&self, w: Work) -> Result<()> {
        match &self.tx {
            Some(tx) => tx
                .send(w)
                .map_err(|_| anyhow::anyhow!("the learning thread stopped")),
            None => Ok(()),
        }
    }

    /// Applies the newest snapshot, if one came, to the acting copy.
    pub fn refresh(&mut self, actor: &mut Agent) -> Result<()> {
        let mut latest = None;
        while let Ok(s) = self.snapshots.try_recv() {
            latest = Some(s);
        }
        if let Some((snap, updates)) = latest {
            actor.apply_snapshot(&snap)?;
            self.updates = updates;
        }
        Ok(())
    }

    /// The learner's updates as of the last snapshot applied.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// Stops the thread once it has done the work queued, and returns the learner.
    pub fn finish(mut self) -> Result<Agent> {
        self.tx = None;
        self.handle
            .join()
            .map_err(|_| anyhow::anyhow!("the learning thread panicked"))?
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::episode::{Method, new_agent};
    use sarcoach_advisor::Regime;

    /// Transitions sent to the thread are learned from in order, exactly as in-process: the
    /// learner that comes back has the updates and the weights of one fed the same transitions
    /// directly; the acting copy follows its snapshots; a save runs on the thread.
    #[test]
    fn the_thread_learns_what_in_process_learning_learns_and_snapshots_reach_the_actor() {
        let dir = sarcoach_config::source_dir();
        let p = sarcoach_config::load(&sarcoach_config::default_files(&dir)).unwrap();
        let fresh = || {
            new_agent(&p.common, &p.learner, Method::Dqn, 7)
                .unwrap()
                .unwrap()
        };
        let (mut direct, learner, mut actor) = (fresh(), fresh(), fresh());
        actor.learning = false;
        let saved = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let s2 = saved.clone();
        let th = Threaded::spawn(learner, move |a, n| {
            s2.lock().unwrap().push((n, a.updates()));
            Ok(())
        })
        .unwrap();
        let len = sarcoach_learn::obs::observation_len(&p.common);
        let meta = ReplayMeta {
            regime: Regime::Nominal,
            d_min: 5.0,
            risk: 0.0,
            in_recommended: false,
            in_avoided: false,
        };
        let mut chooser = fresh();
        for k in 0..400usize {
            let obs: Vec<f32> = (0..len).map(|i| ((i * 7 + k) % 13) as f32 / 13.0).collect();
            let next: Vec<f32> = (0..len)
                .map(|i| ((i * 5 + k + 1) % 11) as f32 / 11.0)
                .collect();
            let d = chooser.act(&obs, None, true).unwrap();
            let (r, done) = ((k % 5) as f64 - 2.0, k % 50 == 49);
            direct.observe(&obs, &d, r, &next, done, meta).unwrap();
            th.send(Work::Step(Box::new(Transition {
                obs,
                decision: d,
                reward: r,
                next_obs: next,
                terminated: done,
                meta,
            })))
            .unwrap();
        }
        th.send(Work::Save(3)).unwrap();
        let learned = th.finish_keeping_snapshots(&mut actor);
        assert!(
            direct.updates() > 0,
            "the transitions are enough to learn from"
        );
        assert_eq!(learned.updates(), direct.updates());
        assert_eq!(
            learned.snapshot(),
            direct.snapshot(),
            "the thread learned exactly what in-process learning did"
        );
        assert_eq!(
            actor.snapshot(),
            direct.snapshot(),
            "the actor follows the last snapshot"
        );
        assert_eq!(*saved.lock().unwrap(), vec![(3, direct.updates())]);
    }

    impl Threaded {
        /// For the test: finish, then apply the snapshots still queued.
        fn finish_keeping_snapshots(mut self, actor: &mut Agent) -> Agent {
            self.tx = None;
            let snapshots = std::mem::replace(&mut self.snapshots, mpsc::channel().1);
            let learner = self.handle.join().unwrap().unwrap();
            let mut latest = None;
            while let Ok(s) = snapshots.try_recv() {
                latest = Some(s);
            }
            if let Some((snap, _)) = latest {
                actor.apply_snapshot(&snap).unwrap();
            }
            learner
        }
    }
}
