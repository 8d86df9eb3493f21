//! The mission node, for a vehicle that is not our simulator: subscribes to the vehicle's `scan`,
//! `odom`, `battery` (and `target`, moving-target delivery) and `cmd_vel`, judges the mission of
//! its `graph.*` parameters with the simulator's own code (`sarcoach_sim::Mission`: captures,
//! outcome, reward, terminated / truncated) and publishes `mission` once per step, stamped like
//! the step's measurements, for the advisor and the learner. One mission per run; once it has
//! ended, later steps are not judged. It exits when the vehicle leaves.
//!
//! What the vehicle executed: lockstep — the command stamped with the previous step (the vehicle
//! steps only on it), so the step waits for it; realtime — the newest command, if younger than
//! `graph.watchdog_ms`, else the vehicle held position.

use anyhow::Result;
use sarcoach_msgs as msg;
use sarcoach_node_mission::{Judge, mission_inputs, mission_loop};
use sarcoach_ros::app::{self, Boot};
use sarcoach_ros::assemble::StepInputs;
use sarcoach_ros::dds::{self, RosNode};
use sarcoach_ros::settings::MissionGraph;
use sarcoach_ros::topics;

fn run() -> Result<()> {
    let Boot { ros, loaded, .. } = app::boot::<MissionGraph>("mission")?;
    let stop = dds::shutdown_flag()?;
    let (params, graph) = (loaded.params, loaded.graph);
    let shared = graph.shared.clone();
    let mut judge = Judge::new(&graph, &params);
    let mut node = RosNode::start("mission", &ros, &loaded.node_tree, &shared)?;
    let inputs = StepInputs::new(&mut node, mission_inputs(graph.task), shared.history_depth)?;
    let cmds =
        node.subscription_for::<msg::TwistStamped>(&topics::CMD_VEL, shared.history_depth)?;
    let mut mission_pub =
        node.publisher_for::<msg::MissionState>(&topics::MISSION, shared.history_depth)?;
    tracing::info!(
        "mission node on {} ({:?}, {} goals)",
        node.topic_name("mission"),
        graph.task,
        graph.goals_m.len() / 2
    );

    app::runtime()?.block_on(mission_loop(
        &mut judge,
        &mut node,
        &inputs,
        &cmds,
        &mut mission_pub,
        &graph,
        &params.common,
        &stop,
    ));
    drop((inputs, cmds, mission_pub));
    node.shutdown();
    Ok(())
}

fn main() -> std::process::ExitCode {
    app::exit(run())
}
