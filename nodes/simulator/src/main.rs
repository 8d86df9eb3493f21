//! The simulator node: runs the core world (`sarcoach-sim`) and publishes `scan`, `odom`,
//! `battery`, `target`, `mission`, `tf` (odom → base_link), `tf_static` (map → odom, and
//! base_link → laser when `graph.laser_yaw_deg` turns the laser) and `map` (transient local,
//! once per world); obeys `cmd_vel`. `graph.odom_in_map` puts the odometry frame elsewhere in the
//! map, as on a vehicle (§G18).
//!
//! * lockstep: publishes step `k`, waits for the command stamped with step `k`'s stamp, steps,
//!   publishes `k+1`; republishes step `k` every `graph.resend_ms` until the command comes
//!   (late joiners, lost best-effort samples). A terminal step is acknowledged by a command too;
//!   then the next episode starts.
//! * realtime: steps at `graph.rate_hz` with the latest valid command; with none for
//!   `graph.watchdog_ms` it holds position (speed 0, no turn) and logs it once.
//!
//! A command that does not translate (NaN, out of bounds, unknown frame) is logged in one line
//! and replaced by holding position. Episode `i` flies `world_seed(graph.seed, i)`.

use anyhow::Result;
use sarcoach_msgs as msg;
use sarcoach_node_simulator::{self as simulator, NodeOutlet, Pubs, Sim};
use sarcoach_ros::app::{self, Boot};
use sarcoach_ros::dds::{self, RosNode};
use sarcoach_ros::frames::stamp;
use sarcoach_ros::settings::SimulatorGraph;
use sarcoach_ros::topics;
use sarcoach_sim::Env;

fn run() -> Result<()> {
    let Boot { ros, loaded, .. } = app::boot::<SimulatorGraph>("simulator")?;
    let stop = dds::shutdown_flag()?;
    let (params, graph) = (loaded.params, loaded.graph);
    let frames = simulator::frames(&params, &graph)?;
    let mut node = RosNode::start("simulator", &ros, &loaded.node_tree, &graph.shared)?;
    let depth = graph.shared.history_depth;
    let pubs = Pubs {
        scan: node.publisher_for(&topics::SCAN, depth)?,
        odom: node.publisher_for(&topics::ODOM, depth)?,
        battery: node.publisher_for(&topics::BATTERY, depth)?,
        target: node.publisher_for(&topics::TARGET, depth)?,
        mission: node.publisher_for(&topics::MISSION, depth)?,
        map: node.publisher_for(&topics::MAP, depth)?,
        tf: node.publisher_for(&topics::TF, depth)?,
    };
    let mut tf_static = node.publisher_for::<msg::TFMessage>(&topics::TF_STATIC, depth)?;
    let statics = frames.tf_static_msg(
        stamp(0, params.common.uav.time_step_s),
        params.common.lidar.num_rays,
    );
    node.publish(&mut tf_static, statics);
    let cmds = node.subscription_for::<msg::TwistStamped>(&topics::CMD_VEL, depth)?;
    let env = Env::new(params.common.clone(), params.simulator.clone())?;
    tracing::info!(
        "simulator on {} ({:?}, {} episodes, seed {})",
        node.topic_name("scan"),
        graph.shared.mode,
        graph.shared.episodes,
        graph.shared.seed
    );
    let mut sim = Sim::new(params, graph, env, frames);
    let mut out = NodeOutlet {
        pubs,
        node: &mut node,
        cmds: &cmds,
    };
    let result = app::runtime()?.block_on(simulator::fly(&mut sim, &mut out, &stop));
    drop(out);
    drop((cmds, tf_static, sim));
    node.shutdown();
    result
}

fn main() -> std::process::ExitCode {
    app::exit(run())
}
