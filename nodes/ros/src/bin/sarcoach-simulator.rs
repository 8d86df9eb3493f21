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
use sarcoach_ros::app::{self, Boot};
use sarcoach_ros::convert::stamp;
use sarcoach_ros::dds::{self, RosNode, latched_qos, reliable_qos, sensor_qos};
use sarcoach_ros::settings::SimulatorGraph;
use sarcoach_ros::simulator::{self, NodeOutlet, Pubs, Sim};
use sarcoach_sim::Env;

fn run() -> Result<()> {
    let Boot { ros, loaded, .. } = app::boot::<SimulatorGraph>("simulator")?;
    let stop = dds::shutdown_flag()?;
    let (params, graph) = (loaded.params, loaded.graph);
    let frames = simulator::frames(&params, &graph)?;
    let mut node = RosNode::start("simulator", &ros, &loaded.node_tree, &graph.shared)?;
    let depth = graph.shared.history_depth;
    let pubs = Pubs {
        scan: node.publisher("scan", sensor_qos(depth))?,
        odom: node.publisher("odom", sensor_qos(depth))?,
        battery: node.publisher("battery", sensor_qos(depth))?,
        target: node.publisher("target", sensor_qos(depth))?,
        mission: node.publisher("mission", reliable_qos(depth))?,
        map: node.publisher("map", latched_qos())?,
        tf: node.publisher("tf", reliable_qos(depth))?,
    };
    let mut tf_static = node.publisher::<msg::TFMessage>("tf_static", latched_qos())?;
    let statics = frames.tf_static_msg(
        stamp(0, params.common.uav.time_step_s),
        params.common.lidar.num_rays,
    );
    node.publish(&mut tf_static, statics);
    let cmds = node.subscription::<msg::TwistStamped>("cmd_vel", reliable_qos(depth))?;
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
