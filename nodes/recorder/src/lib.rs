//! The bag recorder's library half (the binary is wiring): which topics it records and with
//! which QoS, their subscriptions as one stream of serialized samples, the record loop over any
//! such stream (tested here without DDS), and the line `--reindex` reports (docs/design.md §G13).

use anyhow::{Result, bail};
use futures::stream::{self, LocalBoxStream as BoxStream, Stream, StreamExt};
use ros2_client::Subscription;
use sarcoach_msgs::{self as msg, Message};
use sarcoach_ros::bag::{BagWriter, OfferedQos, Reindexed, cdr_bytes};
use sarcoach_ros::dds::{self, RosNode, latched_qos, sensor_qos};
use sarcoach_ros::logline::{Throttle, quoted};
use sarcoach_ros::topics::{self, Offer, TopicSpec};
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

/// Every topic of the graph (the default of `--topics`), in the topic table's order.
pub fn all_topics() -> Vec<String> {
    topics::TOPICS.iter().map(|t| t.name.to_string()).collect()
}

/// The QoS a bag records for `spec`: what the table says its publishers offer.
fn offered(spec: &TopicSpec, depth: usize) -> OfferedQos {
    match spec.offer {
        Offer::BestEffort => OfferedQos {
            reliable: false,
            transient_local: false,
            depth,
        },
        Offer::Reliable => OfferedQos {
            reliable: true,
            transient_local: false,
            depth,
        },
        Offer::Latched => OfferedQos {
            reliable: true,
            transient_local: true,
            depth: 1,
        },
    }
}

/// One serialized sample: its bag channel and its CDR bytes (or why it could not be read).
pub type Sample = (usize, Result<Vec<u8>>);

/// A subscription of any of the graph's types.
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

fn bytes_of<'a, M: Message + 'static>(
    channel: usize,
    s: &'a Subscription<M>,
) -> BoxStream<'a, Sample> {
    s.async_stream()
        .map(move |r| {
            let b = match r {
                Ok((m, _)) => cdr_bytes(&m),
                Err(e) => Err(anyhow::anyhow!("{e:?}")),
            };
            (channel, b)
        })
        .boxed_local()
}

impl Sub {
    fn stream(&self, channel: usize) -> BoxStream<'_, Sample> {
        match self {
            Sub::Scan(s) => bytes_of(channel, s),
            Sub::Odom(s) => bytes_of(channel, s),
            Sub::Battery(s) => bytes_of(channel, s),
            Sub::Target(s) => bytes_of(channel, s),
            Sub::Map(s) => bytes_of(channel, s),
            Sub::Mission(s) => bytes_of(channel, s),
            Sub::Advice(s) => bytes_of(channel, s),
            Sub::Markers(s) => bytes_of(channel, s),
            Sub::Cmd(s) => bytes_of(channel, s),
            Sub::Tf(s) => bytes_of(channel, s),
        }
    }
}

/// The recorder's subscriptions, each with its channel in the bag.
pub struct Recording {
    subs: Vec<(Sub, usize)>,
}

impl Recording {
    /// Subscribes to `topics` (names relative to the node's namespace) and adds each to `bag`
    /// with the QoS its publisher offers; a topic the graph does not have is an error naming it.
    pub fn subscribe(
        node: &mut RosNode,
        bag: &mut BagWriter,
        topics: &[String],
        depth: usize,
    ) -> Result<Self> {
        let mut subs = Vec::new();
        for t in topics {
            let name = node.topic_name(t);
            let Some(spec) = topics::topic(t) else {
                bail!(
                    "--topics: `{t}` is not a topic of the graph (known: {})",
                    all_topics().join(", ")
                );
            };
            let offer = offered(spec, depth);
            let (sub, channel) = match t.as_str() {
                "scan" => (
                    Sub::Scan(node.subscription(t, sensor_qos(depth))?),
                    bag.add_topic::<msg::LaserScan>(&name, offer)?,
                ),
                "odom" => (
                    Sub::Odom(node.subscription(t, sensor_qos(depth))?),
                    bag.add_topic::<msg::Odometry>(&name, offer)?,
                ),
                "battery" => (
                    Sub::Battery(node.subscription(t, sensor_qos(depth))?),
                    bag.add_topic::<msg::BatteryState>(&name, offer)?,
                ),
                "target" => (
                    Sub::Target(node.subscription(t, sensor_qos(depth))?),
                    bag.add_topic::<msg::PointStamped>(&name, offer)?,
                ),
                "map" => (
                    Sub::Map(node.subscription(t, latched_qos())?),
                    bag.add_topic::<msg::OccupancyGrid>(&name, offer)?,
                ),
                // The per-step reliable topics are read best effort (the bag still records the
                // reliable QoS their publishers offer): a reliable reader that dies unannounced
                // (SIGKILL) holds every reliable writer of rustdds 0.15.1 back until its
                // participant's 50 s lease runs out, which stalled the whole graph; a best-effort
                // one holds nothing back (docs/design.md §G13).
                "mission" => (
                    Sub::Mission(node.subscription(t, sensor_qos(depth))?),
                    bag.add_topic::<msg::MissionState>(&name, offer)?,
                ),
                "advice" => (
                    Sub::Advice(node.subscription(t, sensor_qos(depth))?),
                    bag.add_topic::<msg::Advice>(&name, offer)?,
                ),
                "markers" => (
                    Sub::Markers(node.subscription(t, sensor_qos(depth))?),
                    bag.add_topic::<msg::MarkerArray>(&name, offer)?,
                ),
                "cmd_vel" => (
                    Sub::Cmd(node.subscription(t, sensor_qos(depth))?),
                    bag.add_topic::<msg::TwistStamped>(&name, offer)?,
                ),
                "tf" => (
                    Sub::Tf(node.subscription(t, sensor_qos(depth))?),
                    bag.add_topic::<msg::TFMessage>(&name, offer)?,
                ),
                "tf_static" => (
                    Sub::Tf(node.subscription(t, latched_qos())?),
                    bag.add_topic::<msg::TFMessage>(&name, offer)?,
                ),
                other => bail!("the recorder has no reader for the graph's topic `{other}`"),
            };
            subs.push((sub, channel));
        }
        Ok(Recording { subs })
    }

    /// Topics recorded.
    pub fn len(&self) -> usize {
        self.subs.len()
    }

    /// Whether nothing is recorded.
    pub fn is_empty(&self) -> bool {
        self.subs.is_empty()
    }

    /// Every subscription's samples as one stream.
    pub fn samples(&self) -> impl Stream<Item = Sample> + Unpin + '_ {
        stream::select_all(self.subs.iter().map(|(s, c)| s.stream(*c)))
    }
}

/// Nanoseconds since the Unix epoch (a bag's receive time).
pub fn now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

/// Writes every sample of `samples` into `bag`, received at `clock()`, until `stop`; ends the
/// chunk and flushes at least every `flush_every`; a sample that could not be read is logged (at
/// most one line per `log_every`). Once stopping, what is already on its way still goes into the
/// bag (until 200 ms of quiet, at most 2 s), so a bag stopped right after a run holds its last step.
pub async fn record_loop(
    mut samples: impl Stream<Item = Sample> + Unpin,
    bag: &mut BagWriter,
    flush_every: Duration,
    stop: &AtomicBool,
    log_every: Duration,
    clock: impl Fn() -> u64,
) -> Result<()> {
    let mut bad = Throttle::new(log_every);
    let mut take = |bag: &mut BagWriter, (c, r): Sample| -> Result<()> {
        match r {
            Ok(b) => bag.write(c, clock(), &b)?,
            Err(e) => {
                if let Some(more) = bad.line() {
                    tracing::warn!("receiving: {}{more}", quoted(&e.to_string()));
                }
            }
        }
        Ok(())
    };
    let mut flushed = Instant::now();
    while !dds::stopping(stop) {
        tokio::select! {
            Some(s) = samples.next() => take(bag, s)?,
            _ = tokio::time::sleep(Duration::from_millis(100)) => {}
        }
        if flushed.elapsed() >= flush_every {
            bag.flush()?;
            flushed = Instant::now();
        }
    }
    let deadline = tokio::time::Instant::now() + Duration::from_secs(2);
    while let Ok(Some(s)) = tokio::time::timeout_at(
        deadline.min(tokio::time::Instant::now() + Duration::from_millis(200)),
        samples.next(),
    )
    .await
    {
        take(bag, s)?;
    }
    Ok(())
}

/// The line `sarcoach-recorder --reindex DIR` prints for what [`sarcoach_ros::bag::reindex`] did.
pub fn reindex_line(dir: &Path, r: &Reindexed) -> String {
    let total: u64 = r.messages.values().sum();
    let topics: Vec<String> = r.messages.iter().map(|(t, n)| format!("{t} {n}")).collect();
    match &r.kept_original {
        None => format!(
            "bag: {} was whole; rewritten with its metadata ({total} messages: {})",
            dir.display(),
            topics.join(", ")
        ),
        Some(orig) => format!(
            "bag: {} reindexed: {total} messages recovered ({}); the chunk being written when the recorder stopped is lost{}; the original is kept as {}",
            dir.display(),
            topics.join(", "),
            r.stopped
                .as_ref()
                .map(|w| format!(" (reading stopped at: {w})"))
                .unwrap_or_default(),
            orig.display()
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::Ordering;

    fn bag_with_channels(dir: &Path) -> BagWriter {
        let mut bag = BagWriter::create(dir, 4096).unwrap();
        let q = OfferedQos {
            reliable: true,
            transient_local: false,
            depth: 10,
        };
        assert_eq!(
            bag.add_topic::<msg::TwistStamped>("/cmd_vel", q).unwrap(),
            0
        );
        assert_eq!(
            bag.add_topic::<msg::BatteryState>("/battery", q).unwrap(),
            1
        );
        bag
    }

    fn cmd(sec: i32) -> Vec<u8> {
        let mut m = msg::TwistStamped::default();
        m.header.stamp.sec = sec;
        cdr_bytes(&m).unwrap()
    }

    /// Samples that arrive go into the bag in order, with the clock's receive times; one that
    /// could not be read is skipped (logged), not written; after the stop flag, what is still
    /// on its way is drained. Read back through the reindexer (an independent reader of the file).
    #[test]
    fn samples_go_into_the_bag_and_the_tail_is_drained_after_stop() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bag");
        let mut bag = bag_with_channels(&path);
        let stop = AtomicBool::new(false);
        let t = std::cell::Cell::new(1_000u64);
        let clock = || {
            t.set(t.get() + 1);
            t.get()
        };
        // Three samples, an unreadable one, then the stop flag is set while two more are queued.
        let head = stream::iter(vec![
            (0, Ok(cmd(1))),
            (1, Ok(cdr_bytes(&msg::BatteryState::default()).unwrap())),
            (0, Err(anyhow::anyhow!("bad sample"))),
            (0, Ok(cmd(2))),
        ]);
        let flag = stream::once(async {
            stop.store(true, Ordering::SeqCst);
            (0, Ok(cmd(3)))
        });
        let samples = head
            .chain(flag)
            .chain(stream::iter(vec![(0, Ok(cmd(4)))]))
            .boxed_local();
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_time()
            .build()
            .unwrap();
        rt.block_on(record_loop(
            samples,
            &mut bag,
            Duration::from_secs(60),
            &stop,
            Duration::from_secs(1),
            clock,
        ))
        .unwrap();
        assert_eq!(bag.message_count(), 5);
        bag.finish().unwrap();
        let r = sarcoach_ros::bag::reindex(&path).unwrap();
        assert!(r.was_complete && r.kept_original.is_none());
        assert_eq!(r.messages.get("/cmd_vel"), Some(&4));
        assert_eq!(r.messages.get("/battery"), Some(&1));
        assert!(
            reindex_line(&path, &r).contains(
                "was whole; rewritten with its metadata (5 messages: /battery 1, /cmd_vel 4)"
            ),
            "{}",
            reindex_line(&path, &r)
        );
    }
}
