//! The bag recorder node: records chosen topics (default: every topic of the graph) into a
//! rosbag2 bag with MCAP storage that `ros2 bag info/play`, the Python `rosbags` library and
//! Foxglove read. Ctrl-C (SIGINT/SIGTERM) finishes the file and writes `metadata.yaml`, so the
//! bag is complete and readable. Killed outright (SIGKILL, the OOM killer) it leaves a file
//! without summary, footer or metadata: every chunk flushed (at least every
//! `graph.flush_every_s`) survives, and `sarcoach-recorder --reindex DIR` rewrites the bag from
//! them (docs/design.md §G13).

use anyhow::Result;
use clap::Parser;
use sarcoach_node_recorder::{Recording, all_topics, now_ns, record_loop, reindex_line};
use sarcoach_ros::app::{self, Boot};
use sarcoach_ros::bag::{BagWriter, reindex};
use sarcoach_ros::dds::{self, RosNode};
use sarcoach_ros::settings::RecorderGraph;
use std::path::PathBuf;
use std::time::Duration;

/// Arguments besides `--ros-args`.
#[derive(Parser)]
#[command(
    name = "sarcoach-recorder",
    about = "Records sarcoach topics to a rosbag2 MCAP bag"
)]
struct Args {
    /// Bag directory to create [default: bags/sarcoach-<time>].
    #[arg(long, short)]
    output: Option<PathBuf>,
    /// Topics to record, comma-separated, relative to the namespace.
    #[arg(long, value_delimiter = ',', default_values_t = all_topics())]
    topics: Vec<String>,
    /// Record nothing: rewrite bag directory DIR from what its .mcap holds (after a recorder was
    /// killed), like `ros2 bag reindex`; the damaged original is kept as `<file>.damaged`.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["output", "topics"])]
    reindex: Option<PathBuf>,
}

fn run() -> Result<()> {
    let Boot { own, ros, loaded } = app::boot::<RecorderGraph>("recorder")?;
    // clap prints its own usage errors (exit 2) and --help (exit 0).
    let args = Args::parse_from(&own);
    if let Some(dir) = &args.reindex {
        println!("{}", reindex_line(dir, &reindex(dir)?));
        return Ok(());
    }
    let stop = dds::shutdown_flag()?;
    let (graph, shared) = (&loaded.graph, &loaded.graph.shared);
    let output = args
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("bags/sarcoach-{}", now_ns() / 1_000_000_000)));
    let mut node = RosNode::start("recorder", &ros, &loaded.node_tree, shared)?;
    let mut bag = BagWriter::create(&output, graph.chunk_bytes)?;
    let recording = Recording::subscribe(&mut node, &mut bag, &args.topics, shared.history_depth)?;
    tracing::info!(
        "recording {} topics to {}",
        recording.len(),
        output.display()
    );
    let (flush_every, log_every) = (
        Duration::from_secs_f64(graph.flush_every_s),
        Duration::from_secs_f64(shared.log_every_s),
    );
    let result = app::runtime()?.block_on(record_loop(
        recording.samples(),
        &mut bag,
        flush_every,
        &stop,
        log_every,
        now_ns,
    ));
    drop(recording);
    let n = bag.message_count();
    let dir = bag.finish()?;
    node.shutdown();
    result?;
    println!("bag: {} ({n} messages)", dir.display());
    Ok(())
}

fn main() -> std::process::ExitCode {
    app::exit(run())
}
