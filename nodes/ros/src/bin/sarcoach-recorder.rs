//! The bag recorder node: records chosen topics (default: every topic of the graph) into a
//! rosbag2 bag with MCAP storage that `ros2 bag info/play`, the Python `rosbags` library and
//! Foxglove read. Ctrl-C (SIGINT/SIGTERM) finishes the file and writes `metadata.yaml`, so the
//! bag is complete and readable. Killed outright (SIGKILL, the OOM killer) it leaves a file
//! without summary, footer or metadata: every chunk flushed (at least every
//! `graph.flush_every_s`) survives, and `sarcoach-recorder --reindex DIR` rewrites the bag from
//! them (docs/design.md §G13).

use anyhow::{Result, bail};
use clap::Parser;
use futures::stream::{self, LocalBoxStream as BoxStream, StreamExt};
use ros2_client::Subscription;
use sarcoach_msgs::{self as msg, Message};
use sarcoach_ros::app::{self, Boot};
use sarcoach_ros::bag::{BagWriter, OfferedQos, cdr_bytes, reindex};
use sarcoach_ros::dds::{self, RosNode, latched_qos, sensor_qos};
use sarcoach_ros::logline::{Throttle, quoted};
use sarcoach_ros::settings::RecorderGraph;
use std::path::PathBuf;
use std::time::Duration;

const ALL: [&str; 11] = ["scan", "odom", "battery", "target", "map", "mission", "advice", "markers", "cmd_vel", "tf", "tf_static"];

/// Arguments besides `--ros-args`.
#[derive(Parser)]
#[command(name = "sarcoach-recorder", about = "Records sarcoach topics to a rosbag2 MCAP bag")]
struct Args {
    /// Bag directory to create [default: bags/sarcoach-<time>].
    #[arg(long, short)]
    output: Option<PathBuf>,
    /// Topics to record, comma-separated, relative to the namespace.
    #[arg(long, value_delimiter = ',', default_values_t = ALL.map(String::from))]
    topics: Vec<String>,
    /// Record nothing: rewrite bag directory DIR from what its .mcap holds (after a recorder was
    /// killed), like `ros2 bag reindex`; the damaged original is kept as `<file>.damaged`.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["output", "topics"])]
    reindex: Option<PathBuf>,
}

/// A subscription of any of the graph's types, with the QoS its publisher offers.
enum Sub {
    Scan(Subscription<msg::LaserScan>),
    Odom(Subscription<msg::Odometry>),
    Battery(Subscription<msg::BatteryState>),
    Target(Subscription<msg::PointStamped>),
    Map(Subscription<msg::OccupancyGrid>),
    Mission(Subscription<msg::MissionState>),
    Advice(Subscription<msg::Advice>),
    Markers(Subscription<msg::MarkerArray>),
    Cmd(Subscription<msg::TwistStamped>),
    Tf(Subscription<msg::TFMessage>),
}

fn bytes_of<'a, M: Message + 'static>(i: usize, s: &'a Subscription<M>) -> BoxStream<'a, (usize, Result<Vec<u8>>)> {
    s.async_stream()
        .map(move |r| {
            let b = match r {
                Ok((m, _)) => cdr_bytes(&m),
                Err(e) => Err(anyhow::anyhow!("{e:?}")),
            };
            (i, b)
        })
        .boxed_local()
}

impl Sub {
    fn stream(&self, i: usize) -> BoxStream<'_, (usize, Result<Vec<u8>>)> {
        match self {
            Sub::Scan(s) => bytes_of(i, s),
            Sub::Odom(s) => bytes_of(i, s),
            Sub::Battery(s) => bytes_of(i, s),
            Sub::Target(s) => bytes_of(i, s),
            Sub::Map(s) => bytes_of(i, s),
            Sub::Mission(s) => bytes_of(i, s),
            Sub::Advice(s) => bytes_of(i, s),
            Sub::Markers(s) => bytes_of(i, s),
            Sub::Cmd(s) => bytes_of(i, s),
            Sub::Tf(s) => bytes_of(i, s),
        }
    }
}

fn now_ns() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

fn run() -> Result<()> {
    let Boot { own, ros, loaded } = app::boot::<RecorderGraph>("recorder")?;
    // clap prints its own usage errors (exit 2) and --help (exit 0).
    let args = Args::parse_from(&own);
    if let Some(dir) = &args.reindex {
        let r = reindex(dir)?;
        let total: u64 = r.messages.values().sum();
        let topics: Vec<String> = r.messages.iter().map(|(t, n)| format!("{t} {n}")).collect();
        match (&r.kept_original, &r.stopped) {
            (None, _) => println!("bag: {} was whole; rewritten with its metadata ({total} messages: {})", dir.display(), topics.join(", ")),
            (Some(orig), why) => println!(
                "bag: {} reindexed: {total} messages recovered ({}); the chunk being written when the recorder stopped is lost{}; the original is kept as {}",
                dir.display(),
                topics.join(", "),
                why.as_ref().map(|w| format!(" (reading stopped at: {w})")).unwrap_or_default(),
                orig.display()
            ),
        }
        return Ok(());
    }
    let stop = dds::shutdown_flag()?;
    let depth = loaded.graph.shared.history_depth;
    let output = args.output.clone().unwrap_or_else(|| {
        let t = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
        PathBuf::from(format!("bags/sarcoach-{t}"))
    });
    let mut node = RosNode::start("recorder", &ros, &loaded.node_tree, &loaded.graph.shared)?;
    let mut bag = BagWriter::create(&output, loaded.graph.chunk_bytes)?;
    let flush_every = Duration::from_secs_f64(loaded.graph.flush_every_s);
    let mut subs = Vec::new();
    let sensor = OfferedQos { reliable: false, transient_local: false, depth };
    let reliable = OfferedQos { reliable: true, transient_local: false, depth };
    for t in &args.topics {
        let name = node.topic_name(t);
        let (sub, channel) = match t.as_str() {
            "scan" => (Sub::Scan(node.subscription(t, sensor_qos(depth))?), bag.add_topic::<msg::LaserScan>(&name, sensor)?),
            "odom" => (Sub::Odom(node.subscription(t, sensor_qos(depth))?), bag.add_topic::<msg::Odometry>(&name, sensor)?),
            "battery" => (Sub::Battery(node.subscription(t, sensor_qos(depth))?), bag.add_topic::<msg::BatteryState>(&name, sensor)?),
            "target" => (Sub::Target(node.subscription(t, sensor_qos(depth))?), bag.add_topic::<msg::PointStamped>(&name, sensor)?),
            "map" => (Sub::Map(node.subscription(t, latched_qos())?), bag.add_topic::<msg::OccupancyGrid>(&name, OfferedQos { reliable: true, transient_local: true, depth: 1 })?),
            // The per-step reliable topics are read best effort (the bag still records the
            // reliable QoS their publishers offer): a reliable reader that dies unannounced
            // (SIGKILL) holds every reliable writer of rustdds 0.15.1 back until its participant's
            // 50 s lease runs out, which stalled the whole graph; a best-effort one holds nothing
            // back (docs/design.md §G13).
            "mission" => (Sub::Mission(node.subscription(t, sensor_qos(depth))?), bag.add_topic::<msg::MissionState>(&name, reliable)?),
            "advice" => (Sub::Advice(node.subscription(t, sensor_qos(depth))?), bag.add_topic::<msg::Advice>(&name, reliable)?),
            "markers" => (Sub::Markers(node.subscription(t, sensor_qos(depth))?), bag.add_topic::<msg::MarkerArray>(&name, OfferedQos { reliable: true, transient_local: true, depth: 1 })?),
            "cmd_vel" => (Sub::Cmd(node.subscription(t, sensor_qos(depth))?), bag.add_topic::<msg::TwistStamped>(&name, reliable)?),
            "tf" => (Sub::Tf(node.subscription(t, sensor_qos(depth))?), bag.add_topic::<msg::TFMessage>(&name, reliable)?),
            "tf_static" => (Sub::Tf(node.subscription(t, latched_qos())?), bag.add_topic::<msg::TFMessage>(&name, OfferedQos { reliable: true, transient_local: true, depth: 1 })?),
            other => bail!("--topics: `{other}` is not a topic of the graph (known: {})", ALL.join(", ")),
        };
        subs.push((sub, channel));
    }
    tracing::info!("recording {} topics to {}", subs.len(), output.display());
    let rt = app::runtime()?;
    let mut bad = Throttle::new(Duration::from_secs_f64(loaded.graph.shared.log_every_s));
    let mut warn = |e: &dyn std::fmt::Display| {
        if let Some(more) = bad.line() {
            tracing::warn!("receiving: {}{more}", quoted(&e.to_string()));
        }
    };
    let result: Result<()> = rt.block_on(async {
        let mut all = stream::select_all(subs.iter().map(|(s, c)| s.stream(*c)));
        let mut flushed = std::time::Instant::now();
        while !dds::stopping(&stop) {
            tokio::select! {
                Some((c, r)) = all.next() => match r {
                    Ok(b) => bag.write(c, now_ns(), &b)?,
                    Err(e) => warn(&e),
                },
                _ = tokio::time::sleep(Duration::from_millis(100)) => {}
            }
            if flushed.elapsed() >= flush_every {
                bag.flush()?;
                flushed = std::time::Instant::now();
            }
        }
        // Stopping: what is already on its way still goes into the bag (until 200 ms of quiet,
        // at most 2 s), so a bag stopped right after the run ends holds the run's last step.
        let deadline = tokio::time::Instant::now() + Duration::from_secs(2);
        while let Ok(Some((c, r))) = tokio::time::timeout_at(deadline.min(tokio::time::Instant::now() + Duration::from_millis(200)), all.next()).await {
            match r {
                Ok(b) => bag.write(c, now_ns(), &b)?,
                Err(e) => warn(&e),
            }
        }
        Ok(())
    });
    drop(subs);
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
