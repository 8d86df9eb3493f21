//! The bag recorder node: records chosen topics (default: every topic of the graph) into a
//! rosbag2 bag with MCAP storage that `ros2 bag info/play`, the Python `rosbags` library and
//! Foxglove read. Ctrl-C (SIGINT/SIGTERM) finishes the file and writes `metadata.yaml`, so the
//! bag is complete and readable.

use anyhow::{bail, Result};
use clap::Parser;
use futures::stream::{self, LocalBoxStream as BoxStream, StreamExt};
use ros2_client::Subscription;
use sarcoach_msgs::{self as msg, Message};
use sarcoach_ros::logline::{quoted, Throttle};
use sarcoach_ros::app::{self, Boot};
use sarcoach_ros::bag::{cdr_bytes, BagWriter, OfferedQos};
use sarcoach_ros::dds::{self, latched_qos, reliable_qos, sensor_qos, RosNode};
use sarcoach_ros::settings::PlainGraph;
use std::path::PathBuf;
use std::time::Duration;

const ALL: [&str; 10] = ["scan", "odom", "battery", "target", "map", "mission", "advice", "cmd_vel", "tf", "tf_static"];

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
            Sub::Cmd(s) => bytes_of(i, s),
            Sub::Tf(s) => bytes_of(i, s),
        }
    }
}

fn now_ns() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

fn run() -> Result<()> {
    let Boot { own, ros, loaded } = app::boot::<PlainGraph>("recorder")?;
    // clap prints its own usage errors (exit 2) and --help (exit 0).
    let args = Args::parse_from(&own);
    let stop = dds::shutdown_flag()?;
    let depth = loaded.graph.shared.history_depth;
    let output = args.output.clone().unwrap_or_else(|| {
        let t = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
        PathBuf::from(format!("bags/sarcoach-{t}"))
    });
    let mut node = RosNode::start("recorder", &ros, &loaded.node_tree, &loaded.graph.shared)?;
    let mut bag = BagWriter::create(&output)?;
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
            "map" => (
                Sub::Map(node.subscription(t, latched_qos())?),
                bag.add_topic::<msg::OccupancyGrid>(&name, OfferedQos { reliable: true, transient_local: true, depth: 1 })?,
            ),
            "mission" => (Sub::Mission(node.subscription(t, reliable_qos(depth))?), bag.add_topic::<msg::MissionState>(&name, reliable)?),
            "advice" => (Sub::Advice(node.subscription(t, reliable_qos(depth))?), bag.add_topic::<msg::Advice>(&name, reliable)?),
            "cmd_vel" => (Sub::Cmd(node.subscription(t, reliable_qos(depth))?), bag.add_topic::<msg::TwistStamped>(&name, reliable)?),
            "tf" => (Sub::Tf(node.subscription(t, reliable_qos(depth))?), bag.add_topic::<msg::TFMessage>(&name, reliable)?),
            "tf_static" => (
                Sub::Tf(node.subscription(t, latched_qos())?),
                bag.add_topic::<msg::TFMessage>(&name, OfferedQos { reliable: true, transient_local: true, depth: 1 })?,
            ),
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
        while !dds::stopping(&stop) {
            tokio::select! {
                Some((c, r)) = all.next() => match r {
                    Ok(b) => bag.write(c, now_ns(), &b)?,
                    Err(e) => warn(&e),
                },
                _ = tokio::time::sleep(Duration::from_millis(100)) => {}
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
