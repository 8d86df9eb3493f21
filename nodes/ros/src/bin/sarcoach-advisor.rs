//! The advisor node: the fixed rule-based advisor (`sarcoach-advisor`) behind DDS. Subscribes to
//! `scan`, `odom`, `battery` and `mission` (which carries the goals and the observed target) and
//! publishes one `advice` (sarcoach_msgs/Advice) per step, stamped like the step's measurements.
//! The advisor is stateful (stuck detector): it advises each stamp once, republishes that advice
//! when the simulator repeats a step, and resets when a new episode starts.

use anyhow::Result;
use futures::StreamExt;
use sarcoach_advisor::Advisor;
use sarcoach_msgs as msg;
use sarcoach_ros::app::{self, Boot};
use sarcoach_ros::convert;
use sarcoach_ros::logline::{quoted, Throttle};
use sarcoach_ros::dds::{self, reliable_qos, RosNode};
use sarcoach_ros::settings::PlainGraph;
use sarcoach_ros::sync::{key, Admit, Key, Pending, StampGate, StepSubs};
use std::time::Duration;

fn run() -> Result<()> {
    let Boot { ros, loaded, .. } = app::boot::<PlainGraph>("advisor")?;
    let stop = dds::shutdown_flag()?;
    let params = loaded.params;
    let depth = loaded.graph.shared.history_depth;
    let graph_log_every_s = loaded.graph.shared.log_every_s;
    let mode = loaded.graph.shared.mode;
    let resync_after_s = loaded.graph.shared.resync_after_s;
    let mut node = RosNode::start("advisor", &ros, &loaded.node_tree, &loaded.graph.shared)?;
    let subs = StepSubs::new(&mut node, depth)?;
    let advice_pub = node.publisher::<msg::Advice>("advice", reliable_qos(depth))?;
    let mut advisor = Advisor::new(params.advisor.clone(), params.common.clone())?;
    tracing::info!("advisor on {}", node.topic_name("advice"));

    let rt = app::runtime()?;
    rt.block_on(async {
        let (scans, odoms, batteries, missions) = (subs.scan.async_stream(), subs.odom.async_stream(), subs.battery.async_stream(), subs.mission.async_stream());
        futures::pin_mut!(scans, odoms, batteries, missions);
        let (mut scan, mut odom, mut battery, mut mission) = (Pending::default(), Pending::default(), Pending::default(), Pending::default());
        let mut last: Option<(Key, msg::Advice)> = None;
        let mut episode: Option<u32> = None;
        let every = Duration::from_secs_f64(graph_log_every_s);
        let mut rejected = Throttle::new(every);
        let mut gate = StampGate::new(params.common.uav.time_step_s, mode, Duration::from_secs_f64(resync_after_s), every);
        while !dds::stopping(&stop) {
            node.watch(&subs.counted());
            let k: Key = tokio::select! {
                Some(Ok((m, _))) = scans.next() => { let k = key(&m.header.stamp); if gate.admit(k, "scan") == Admit::No { continue } scan.insert(k, m); k }
                Some(Ok((m, _))) = odoms.next() => { let k = key(&m.header.stamp); if gate.admit(k, "odom") == Admit::No { continue } odom.insert(k, m); k }
                Some(Ok((m, _))) = batteries.next() => { let k = key(&m.header.stamp); if gate.admit(k, "battery") == Admit::No { continue } battery.insert(k, m); k }
                Some(Ok((m, _))) = missions.next() => { let k = key(&m.header.stamp); if gate.admit(k, "mission") == Admit::No { continue } mission.insert(k, m); k }
                _ = tokio::time::sleep(Duration::from_millis(100)) => continue,
            };
            if let Some((lk, a)) = &last {
                // Older than the last step: ignored, unless the gate is resynchronising.
                if k == *lk || (k < *lk && !gate.stalled()) {
                    // A repeated step: the same advice again (once all of it has come again).
                    if k == *lk && scan.has(&k) && odom.has(&k) && battery.has(&k) && mission.has(&k) {
                        scan.take(&k); odom.take(&k); battery.take(&k); mission.take(&k);
                        if let Err(e) = advice_pub.publish(a.clone()) { tracing::warn!("publishing advice: {e:?}"); }
                    }
                    continue;
                }
            }
            if !(scan.has(&k) && odom.has(&k) && battery.has(&k) && mission.has(&k)) {
                continue;
            }
            let (Some(s), Some(o), Some(b), Some(m)) = (scan.take(&k), odom.take(&k), battery.take(&k), mission.take(&k)) else { continue };
            gate.done(k);
            if let Some(h) = gate.horizon() {
                // Whatever waits beyond the next step can never complete: a foreign publisher's.
                scan.drop_after(&h); odom.drop_after(&h); battery.drop_after(&h); mission.drop_after(&h);
            }
            let obs = match convert::observation_from(&s, &o, &b, &m, &params.common) {
                Ok(obs) => obs,
                Err(e) => {
                    if let Some(more) = rejected.line() {
                        tracing::warn!("step {}: measurements rejected ({}); no advice{more}", m.step, quoted(&e.to_string()));
                    }
                    continue;
                }
            };
            if episode != Some(m.episode) || m.step == 0 {
                advisor.reset();
                episode = Some(m.episode);
            }
            let advice = advisor.advise(&obs.measurement, &obs.task_view());
            let out = convert::advice_msg(s.header.stamp, m.step, &advice);
            if let Err(e) = advice_pub.publish(out.clone()) {
                tracing::warn!("publishing advice: {e:?}");
            }
            last = Some((k, out));
        }
    });
    drop((subs, advice_pub));
    node.shutdown();
    Ok(())
}

fn main() -> std::process::ExitCode {
    app::exit(run())
}
