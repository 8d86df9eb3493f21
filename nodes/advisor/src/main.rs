//! The advisor node: the fixed rule-based advisor (`sarcoach-advisor`) behind DDS. Subscribes to
//! `scan`, `odom`, `battery` and `mission` (which carries the goals and the observed target) and
//! publishes one `advice` (sarcoach_msgs/Advice) per step, stamped like the step's measurements,
//! and (`graph.markers`) the same step drawn as `markers` for RViz/Foxglove.
//! The advisor is stateful (stuck detector): it advises each stamp once, republishes that advice
//! when the simulator repeats a step, and resets when a new episode starts.

use anyhow::Result;
use sarcoach_msgs as msg;
use sarcoach_node_advisor::{AdviceStepper, INPUTS, advise_loop};
use sarcoach_ros::app::{self, Boot};
use sarcoach_ros::assemble::StepInputs;
use sarcoach_ros::dds::{self, RosNode};
use sarcoach_ros::settings::AdvisorGraph;
use sarcoach_ros::topics;

fn run() -> Result<()> {
    let Boot { ros, loaded, .. } = app::boot::<AdvisorGraph>("advisor")?;
    let stop = dds::shutdown_flag()?;
    let (params, style, shared) = (
        loaded.params,
        loaded.graph.marker_style(),
        loaded.graph.shared,
    );
    let mut node = RosNode::start("advisor", &ros, &loaded.node_tree, &shared)?;
    let inputs = StepInputs::new(&mut node, &INPUTS, shared.history_depth)?;
    let mut advice_pub =
        node.publisher_for::<msg::Advice>(&topics::ADVICE, shared.history_depth)?;
    let mut markers_pub = if loaded.graph.markers {
        Some(node.publisher_for::<msg::MarkerArray>(&topics::MARKERS, shared.history_depth)?)
    } else {
        None
    };
    let mut stepper = AdviceStepper::new(&params, &shared)?;
    tracing::info!("advisor on {}", node.topic_name("advice"));
    let markers = markers_pub.as_mut().map(|p| (p, &style));
    app::runtime()?.block_on(advise_loop(
        &mut stepper,
        &mut node,
        &inputs,
        &mut advice_pub,
        markers,
        &shared,
        &stop,
    ));
    drop((inputs, advice_pub, markers_pub));
    node.shutdown();
    Ok(())
}

fn main() -> std::process::ExitCode {
    app::exit(run())
}
