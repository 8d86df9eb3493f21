//! The advisor node's work, apart from its process wiring (`src/main.rs`):
//! [`AdviceStepper`] turns one complete step's measurements and mission into its advice — the
//! rules of `sarcoach-advisor`, reset when a new episode starts, the regime from the sectors the
//! scan saw (§G19) — and [`advise_loop`] feeds it from the node's subscriptions and publishes the
//! advice (and, while someone reads them, the markers). The stepper needs no DDS.

use anyhow::Result;
use sarcoach_advisor::Advisor;
use sarcoach_config::AdvisorSide;
use sarcoach_msgs as msg;
use sarcoach_ros::assemble::{StepInputs, Topic};
use sarcoach_ros::convert;
use sarcoach_ros::dds::{RosNode, Writer};
use sarcoach_ros::logline::{Throttle, quoted};
use sarcoach_ros::markers::{MarkerStyle, markers_msg};
use sarcoach_ros::settings::Shared;
use sarcoach_ros::steps::{StepEvent, StepLoop};
use sarcoach_ros::tf::Placement;
use std::time::Duration;

/// The topics an advisor's step is made of.
pub const INPUTS: [Topic; 4] = [Topic::Scan, Topic::Odom, Topic::Battery, Topic::Mission];

/// One complete step's measurements and mission in, its advice out.
pub struct AdviceStepper<'a> {
    params: &'a AdvisorSide,
    advisor: Advisor,
    unobserved_range_m: f64,
    /// The episode advised last.
    episode: Option<u32>,
    rejected: Throttle,
}

impl<'a> AdviceStepper<'a> {
    /// The advisor of `params`, reading scans as `shared` says.
    pub fn new(params: &'a AdvisorSide, shared: &Shared) -> Result<Self> {
        Ok(AdviceStepper {
            params,
            advisor: Advisor::new(params.advisor.clone(), params.common.clone())?,
            unobserved_range_m: shared.unobserved_range_m,
            episode: None,
            rejected: Throttle::new(Duration::from_secs_f64(shared.log_every_s)),
        })
    }

    /// The advice for step `m` (with its scan `s`, odometry `o`, battery `b`, placed by `place`),
    /// stamped like the scan, and the vehicle's position in the map; `None` (logged) when the
    /// measurements are rejected.
    pub fn step(
        &mut self,
        s: &msg::LaserScan,
        o: &msg::Odometry,
        b: &msg::BatteryState,
        m: &msg::MissionState,
        place: &Placement,
    ) -> Option<(msg::Advice, (f64, f64))> {
        let (obs, seen) = match convert::observation_seen_from(
            s,
            o,
            b,
            m,
            &self.params.common,
            self.unobserved_range_m,
            place,
        ) {
            Ok(x) => x,
            Err(e) => {
                if let Some(more) = self.rejected.line() {
                    tracing::warn!(
                        "step {}: measurements rejected ({}); no advice{more}",
                        m.step,
                        quoted(&e.to_string())
                    );
                }
                return None;
            }
        };
        if self.episode != Some(m.episode) || m.step == 0 {
            self.advisor.reset();
            self.episode = Some(m.episode);
        }
        // The regime from the sectors the scan saw (a vehicle's narrower field of view, §G19).
        let advice = self
            .advisor
            .advise_seen(&obs.measurement, &obs.task_view(), Some(&seen));
        let at = obs.measurement.position;
        Some((
            convert::advice_msg(s.header.stamp, m.step, &advice),
            (at.x, at.y),
        ))
    }

    /// Step at stamp `k` misses its input `t`: no advice (logged).
    pub fn stale(&mut self, k: sarcoach_ros::sync::Key, t: Topic) {
        if let Some(more) = self.rejected.line() {
            tracing::warn!(
                "step at {}.{:09} s: no {} within graph.stale_after_ms; no advice{more}",
                k.0,
                k.1,
                t.name()
            );
        }
    }
}

/// Feeds `stepper` from `inputs` until a stop is asked, publishing each step's advice on
/// `advice_pub` (again when a step repeats) and, after it and only while a reader is matched,
/// its markers on `markers` (publishing them costs lockstep ~13 % of its steps per second, CHANGELOG.md).
pub async fn advise_loop(
    stepper: &mut AdviceStepper<'_>,
    node: &mut RosNode,
    inputs: &StepInputs,
    advice_pub: &mut Writer<msg::Advice>,
    mut markers: Option<(&mut Writer<msg::MarkerArray>, &MarkerStyle)>,
    shared: &Shared,
    stop: &std::sync::atomic::AtomicBool,
) {
    let time_step = stepper.params.common.uav.time_step_s;
    let mut steps = StepLoop::new(inputs, &INPUTS, shared, time_step);
    let mut last: Option<msg::Advice> = None;
    while let Some(event) = steps.next(node, stop).await {
        let step = match event {
            StepEvent::Stale(k, t) => {
                stepper.stale(k, t);
                last = None;
                continue;
            }
            StepEvent::Repeat(_) => {
                // A repeated step: the same advice again.
                if let Some(a) = &last {
                    node.publish(advice_pub, a.clone());
                }
                continue;
            }
            StepEvent::Left => continue,
            StepEvent::Extra(never) => match never {},
            StepEvent::Step(_, step) => step,
        };
        let (Some(s), Some(o), Some(b), Some(m)) =
            (&step.scan, &step.odom, &step.battery, &step.mission)
        else {
            continue;
        };
        let Some((out, at)) = stepper.step(s, o, b, m, &step.place) else {
            last = None;
            continue;
        };
        node.publish(advice_pub, out.clone());
        if let Some((p, style)) = markers.as_mut()
            && p.readers(node) > 0
        {
            let msg = markers_msg(&out, m, at, &stepper.params.common, style);
            node.publish(p, msg);
        }
        last = Some(out);
    }
}
