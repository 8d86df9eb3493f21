//! The advisor node: the fixed rule-based advisor (`sarcoach-advisor`) behind DDS. Subscribes to
//! `scan`, `odom`, `battery` and `mission` (which carries the goals and the observed target) and
//! publishes one `advice` (sarcoach_msgs/Advice) per step, stamped like the step's measurements,
//! and (`graph.markers`) the same step drawn as `markers` for RViz/Foxglove.
//! The advisor is stateful (stuck detector): it advises each stamp once, republishes that advice
//! when the simulator repeats a step, and resets when a new episode starts.

use anyhow::Result;
use sarcoach_advisor::Advisor;
use sarcoach_msgs as msg;
use sarcoach_ros::app::{self, Boot};
use sarcoach_ros::assemble::{Assembled, Assembler, StepInputs, Topic, next_part};
use sarcoach_ros::convert;
use sarcoach_ros::dds::{self, RosNode, latched_qos, reliable_qos};
use sarcoach_ros::logline::{Throttle, quoted};
use sarcoach_ros::markers::markers_msg;
use sarcoach_ros::settings::AdvisorGraph;
use sarcoach_ros::sync::StampGate;
use std::time::Duration;

const INPUTS: [Topic; 4] = [Topic::Scan, Topic::Odom, Topic::Battery, Topic::Mission];

fn run() -> Result<()> {
    let Boot { ros, loaded, .. } = app::boot::<AdvisorGraph>("advisor")?;
    let stop = dds::shutdown_flag()?;
    let (params, style, shared) = (loaded.params, loaded.graph.marker_style(), loaded.graph.shared);
    let show = loaded.graph.markers;
    let mut node = RosNode::start("advisor", &ros, &loaded.node_tree, &shared)?;
    let inputs = StepInputs::new(&mut node, &INPUTS, shared.history_depth)?;
    let advice_pub = node.publisher::<msg::Advice>("advice", reliable_qos(shared.history_depth))?;
    let markers_pub = if show { Some(node.publisher::<msg::MarkerArray>("markers", latched_qos())?) } else { None };
    let mut advisor = Advisor::new(params.advisor.clone(), params.common.clone())?;
    tracing::info!("advisor on {}", node.topic_name("advice"));

    let every = Duration::from_secs_f64(shared.log_every_s);
    let gate = StampGate::new(params.common.uav.time_step_s, shared.mode, Duration::from_secs_f64(shared.resync_after_s), every);
    let mut steps = Assembler::new(&INPUTS, gate).sampling(shared.sample_wait(), shared.stale_after());
    let (mut rejected, mut undecodable) = (Throttle::new(every), Throttle::new(every));
    let rt = app::runtime()?;
    rt.block_on(async {
        let parts = inputs.stream();
        futures::pin_mut!(parts);
        let mut last: Option<msg::Advice> = None;
        let mut episode: Option<u32> = None;
        while !dds::stopping(&stop) {
            node.watch(&inputs.counted());
            let got = match next_part(&mut parts, &mut undecodable, steps.wait_hint(Duration::from_millis(100))).await {
                Some(part) => steps.push(part),
                None => steps.poll(),
            };
            let (s, o, b, m, place) = match got {
                Assembled::Nothing => continue,
                Assembled::Stale(k, t) => {
                    if let Some(more) = rejected.line() {
                        tracing::warn!("step at {}.{:09} s: no {} within graph.stale_after_ms; no advice{more}", k.0, k.1, t.name());
                    }
                    last = None;
                    continue;
                }
                Assembled::Repeat(_) => {
                    // A repeated step: the same advice again.
                    if let Some(a) = &last
                        && let Err(e) = advice_pub.publish(a.clone())
                    {
                        tracing::warn!("publishing advice: {e:?}");
                    }
                    continue;
                }
                Assembled::Step(_, step) => match (step.scan, step.odom, step.battery, step.mission) {
                    (Some(s), Some(o), Some(b), Some(m)) => (s, o, b, m, step.place),
                    _ => continue,
                },
            };
            let (obs, seen) = match convert::observation_seen_from(&s, &o, &b, &m, &params.common, shared.unobserved_range_m, &place) {
                Ok(x) => x,
                Err(e) => {
                    if let Some(more) = rejected.line() {
                        tracing::warn!("step {}: measurements rejected ({}); no advice{more}", m.step, quoted(&e.to_string()));
                    }
                    last = None;
                    continue;
                }
            };
            if episode != Some(m.episode) || m.step == 0 {
                advisor.reset();
                episode = Some(m.episode);
            }
            // The regime from the sectors the scan saw (a vehicle's narrower field of view, §G19).
            let advice = advisor.advise_seen(&obs.measurement, &obs.task_view(), Some(&seen));
            let out = convert::advice_msg(s.header.stamp, m.step, &advice);
            if let Err(e) = advice_pub.publish(out.clone()) {
                tracing::warn!("publishing advice: {e:?}");
            }
            // After the advice, and only while something subscribes (a viewer, a recorder):
            // publishing them costs lockstep ~13 % of its steps per second (README).
            if let Some(p) = markers_pub.as_ref().filter(|p| p.get_subscription_count(&node.node) > 0) {
                let at = obs.measurement.position;
                if let Err(e) = p.publish(markers_msg(&out, &m, (at.x, at.y), &params.common, &style)) {
                    tracing::warn!("publishing markers: {e:?}");
                }
            }
            last = Some(out);
        }
    });
    drop((inputs, advice_pub, markers_pub));
    node.shutdown();
    Ok(())
}

fn main() -> std::process::ExitCode {
    app::exit(run())
}
