//! The loop skeleton of every node that answers steps (advisor, learner-controller, mission):
//! one [`StepLoop`] subscribes nothing itself, it reads the node's [`StepInputs`], assembles
//! them into steps with the stamp gate of the graph's mode, and hands the node one [`StepEvent`]
//! at a time — a complete step, a repeat of the last one, a stale one (realtime), an item of the
//! node's own extra stream (the mission node's commands), or the departure of the peer it
//! watches. It keeps the node's health report going (`RosNode::watch`) and logs undecodable
//! samples, throttled. What a node does with each event is its own loop's body.

use crate::assemble::{Assembled, Assembler, Part, StepInputs, StepMsgs, Topic, Undecodable};
use crate::dds::{self, RosNode};
use crate::guard::Departure;
use crate::logline::{Throttle, quoted};
use crate::settings::Shared;
use crate::sync::{Key, StampGate};
use futures::{Stream, StreamExt};
use std::convert::Infallible;
use std::pin::Pin;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

/// The longest a loop waits for a message before it polls the assembler again.
const LONGEST_WAIT: Duration = Duration::from_millis(100);

/// What the node's loop gets next.
#[derive(Debug)]
pub enum StepEvent<X> {
    /// A new complete step, in stamp order.
    Step(Key, Box<StepMsgs>),
    /// Every topic repeated the step completed last: answer it again, as before.
    Repeat(Key),
    /// Realtime: the step's own messages came, but a vehicle input it needs did not within
    /// `graph.stale_after_ms` (the topic named) — do not act on it.
    Stale(Key, Topic),
    /// An item of the node's extra stream ([`StepLoop::next_with`]).
    Extra(X),
    /// The watched peer ([`StepLoop::watching`]) has been without a writer for
    /// `graph.left_after_s`.
    Left,
}

type Parts<'a> = Pin<Box<dyn Stream<Item = Result<Part, Undecodable>> + 'a>>;

/// A node's step loop over its inputs.
pub struct StepLoop<'a> {
    inputs: &'a StepInputs,
    parts: Parts<'a>,
    steps: Assembler,
    undecodable: Throttle,
    peer: Option<(Topic, Departure)>,
    /// Whether `tf` was asked for (once, whether or not the subscription could be made).
    tf_asked: bool,
}

impl<'a> StepLoop<'a> {
    /// Steps of `topics` read from `inputs`, gated for the mode in `shared`, at the mission's
    /// time step `time_step_s`.
    pub fn new(
        inputs: &'a StepInputs,
        topics: &'static [Topic],
        shared: &Shared,
        time_step_s: f64,
    ) -> Self {
        let every = Duration::from_secs_f64(shared.log_every_s);
        let gate = StampGate::new(
            time_step_s,
            shared.mode,
            Duration::from_secs_f64(shared.resync_after_s),
            every,
        );
        Self {
            inputs,
            parts: Box::pin(inputs.stream()),
            steps: Assembler::new(topics, gate)
                .sampling(shared.sample_wait(), shared.stale_after())
                .tf_wait(Duration::from_secs_f64(shared.tf_wait_s)),
            undecodable: Throttle::new(every),
            peer: None,
            tf_asked: false,
        }
    }

    /// Also reports [`StepEvent::Left`] once the writers of `topic` have been gone for
    /// `shared.left_after_s` after one was seen (checked while no step is assembled).
    pub fn watching(mut self, topic: Topic, shared: &Shared) -> Self {
        self.peer = Some((topic, Departure::new(shared.left_after())));
        self
    }

    /// The next event; `None` once a stop is asked.
    pub async fn next(
        &mut self,
        node: &mut RosNode,
        stop: &AtomicBool,
    ) -> Option<StepEvent<Infallible>> {
        self.next_with(
            node,
            stop,
            None::<&mut futures::stream::Pending<Infallible>>,
        )
        .await
    }

    /// The next event, the items of `extra` among them; `None` once a stop is asked.
    pub async fn next_with<X, S: Stream<Item = X> + Unpin>(
        &mut self,
        node: &mut RosNode,
        stop: &AtomicBool,
        mut extra: Option<&mut S>,
    ) -> Option<StepEvent<X>> {
        loop {
            if dds::stopping(stop) {
                return None;
            }
            node.watch(&self.inputs.counted(), Some(self.steps.last_step_at()));
            if !self.tf_asked && self.steps.wants_tf() {
                self.tf_asked = true;
                if let Err(e) = self.inputs.read_tf(node) {
                    tracing::warn!("cannot read tf: {e:#}; steps that need it wait");
                }
            }
            let wait = self.steps.wait_hint(LONGEST_WAIT);
            let tf = self.inputs.tf();
            let tf_next = async move {
                match tf {
                    Some(s) => s.async_take().await,
                    None => std::future::pending().await,
                }
            };
            let extra_next = async {
                match extra.as_mut() {
                    Some(s) => s.next().await,
                    None => std::future::pending().await,
                }
            };
            let got = tokio::select! {
                p = self.parts.next() => match p {
                    Some(Ok(p)) => {
                        if let Some((topic, peer)) = &mut self.peer
                            && p.topic() == *topic
                        {
                            peer.seen();
                        }
                        self.steps.push(p)
                    }
                    Some(Err((topic, e))) => {
                        if let Some(more) = self.undecodable.line() {
                            tracing::warn!("{}: {}{more}", topic.name(), quoted(&e));
                        }
                        self.steps.poll()
                    }
                    None => self.steps.poll(),
                },
                t = tf_next => match t {
                    Ok((m, _)) => self.steps.push(Part::Tf(m)),
                    Err(e) => {
                        if let Some(more) = self.undecodable.line() {
                            tracing::warn!("tf: {}{more}", quoted(&format!("{e:?}")));
                        }
                        self.steps.poll()
                    }
                },
                x = extra_next => match x {
                    Some(x) => return Some(StepEvent::Extra(x)),
                    None => continue,
                },
                _ = tokio::time::sleep(wait) => match self.steps.poll() {
                    Assembled::Nothing => {
                        if let Some((topic, peer)) = &mut self.peer
                            && peer.left(self.inputs.publishers(node, *topic), Instant::now())
                        {
                            return Some(StepEvent::Left);
                        }
                        Assembled::Nothing
                    }
                    other => other,
                },
            };
            match got {
                Assembled::Nothing => {}
                Assembled::Repeat(k) => return Some(StepEvent::Repeat(k)),
                Assembled::Step(k, s) => return Some(StepEvent::Step(k, s)),
                Assembled::Stale(k, t) => return Some(StepEvent::Stale(k, t)),
            }
        }
    }
}
