//! The learner-controller node: subscribes to `scan`, `odom`, `battery`, `mission` and `advice`,
//! rebuilds the observation from them with the core's own functions, takes the reward and
//! `terminated` from `mission` (the mission decides them, in the simulator or in
//! `sarcoach-mission`), acts with
//! the eq. (10) arbitration (or the advisor-only policy) and publishes `cmd_vel` stamped like the
//! step it answers; learns online with candle (`sarcoach-learn`). One line per episode on stdout.
//! `--load` a checkpoint (of `sarcoach train` too); one is saved at shutdown (`--save`) and every
//! `graph.save_every_episodes` episodes.
//!
//! Learner seeding and episode numbering are those of `sarcoach train`, so a lockstep run gives
//! the same episodes as `sarcoach train --seed S` in-process (tests/graph_lockstep.rs checks it).

use anyhow::{Context, Result};
use clap::Parser;
use sarcoach_episode::checkpoint as train;
use sarcoach_learn::Agent;
use sarcoach_msgs as msg;
use sarcoach_node_learner::{INPUTS, Learning, Stepper, control_loop};
use sarcoach_ros::app::{self, Boot};
use sarcoach_ros::assemble::StepInputs;
use sarcoach_ros::dds::{self, RosNode};
use sarcoach_ros::settings::{LearnerGraph, Mode};
use sarcoach_ros::topics;
use std::path::PathBuf;

/// Arguments besides `--ros-args`.
#[derive(Parser)]
#[command(
    name = "sarcoach-learner",
    about = "The sarcoach learner-controller node"
)]
struct Args {
    /// Start from this checkpoint directory (model.safetensors + checkpoint.json).
    #[arg(long)]
    load: Option<PathBuf>,
    /// Checkpoint directory written at shutdown and every graph.save_every_episodes episodes.
    #[arg(long, default_value = "checkpoints/learner")]
    save: PathBuf,
    /// Write no checkpoint.
    #[arg(long)]
    no_save: bool,
    /// Also append one JSON line per episode here.
    #[arg(long)]
    episodes_out: Option<PathBuf>,
    /// Write timing figures here at exit (JSON): steps per second and the latency from publishing
    /// a command to holding every message of the next step.
    #[arg(long)]
    stats_out: Option<PathBuf>,
}

fn run() -> Result<()> {
    let Boot { own, ros, loaded } = app::boot::<LearnerGraph>("learner")?;
    // clap prints its own usage errors (exit 2) and --help (exit 0).
    let args = Args::parse_from(&own);
    let stop = dds::shutdown_flag()?;
    let (params, graph) = (loaded.params, loaded.graph);
    let (method, seed) = (graph.method, graph.shared.seed);
    let (dir, no_save, p) = (args.save.clone(), args.no_save, params.clone());
    let guidance = sarcoach_node_learner::guidance_of(method, args.load.as_deref())?;
    let save = move |a: &Agent, n: u64| {
        if no_save {
            return Ok(());
        }
        train::save(&dir, a, method, seed, n, &p)?;
        match &guidance {
            Some(g) => sarcoach_episode::checkpoint::write_guidance(&dir, g),
            None => Ok(()),
        }
    };
    let realtime = graph.shared.mode == Mode::Realtime;
    let mut learning = Learning::new(
        &params,
        method,
        graph.execution.execution(),
        seed,
        args.load.as_deref(),
        graph.learning,
        realtime,
        save.clone(),
    )?;
    let done = learning.done;

    let mut node = RosNode::start("learner", &ros, &loaded.node_tree, &graph.shared)?;
    let inputs = StepInputs::new(&mut node, &INPUTS, graph.shared.history_depth)?;
    let mut cmd_pub =
        node.publisher_for::<msg::TwistStamped>(&topics::CMD_VEL, graph.shared.history_depth)?;
    tracing::info!(
        "learner {} on {} (execution {:?}, explore {}, learning {})",
        method.name(),
        node.topic_name("cmd_vel"),
        graph.execution,
        graph.explore,
        graph.learning
    );
    let mut stepper = Stepper::new(
        &params,
        learning.policy(graph.explore),
        &graph.shared,
        graph.save_every_episodes,
        done,
        &save,
    )?;
    let result = app::runtime()?.block_on(control_loop(
        &mut stepper,
        &mut node,
        &inputs,
        &mut cmd_pub,
        &graph.shared,
        &stop,
        args.episodes_out.as_deref(),
    ));
    let stats = stepper.timing().report();
    drop(stepper);
    tracing::info!("control loop: {stats}");
    if let Some(p) = &args.stats_out {
        std::fs::write(p, stats.to_string() + "\n")
            .with_context(|| format!("writing {}", p.display()))?;
    }
    let saved = match (&result, learning.finish()?) {
        (Ok(finished), Some(a)) => save(&a, done + finished),
        _ => Ok(()),
    };
    drop((inputs, cmd_pub));
    node.shutdown();
    result.and(saved)?;
    Ok(())
}

fn main() -> std::process::ExitCode {
    if let Some(code) = sarcoach_episode::reexec_single_threaded() {
        return code;
    }
    app::exit(run())
}
