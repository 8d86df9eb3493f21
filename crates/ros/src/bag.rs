//! rosbag2 bags with MCAP storage, as `ros2 bag record -s mcap` writes them: header profile
//! `ros2`; one `ros2msg` schema per type holding the full text of the type and of every nested
//! type; channels with `cdr` encoding and the `offered_qos_profiles` / `topic_type_hash` metadata;
//! messages as CDR with the 4-byte encapsulation header; and `metadata.yaml` (version 9) beside
//! the `.mcap`, whose QoS text is the channel's (docs/platform-facts.md lists what readers need).

use anyhow::{Context, Result, bail};
use sarcoach_msgs::{Message, bag_schema};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// CDR little-endian with the encapsulation header `00 01 00 00`, as DDS sends it.
pub fn cdr_bytes<M: Serialize>(m: &M) -> Result<Vec<u8>> {
    let body =
        cdr_encoding::to_vec::<M, byteorder::LittleEndian>(m).context("CDR serialisation")?;
    let mut out = Vec::with_capacity(body.len() + 4);
    out.extend_from_slice(&[0, 1, 0, 0]);
    out.extend_from_slice(&body);
    Ok(out)
}

/// The QoS a publisher offers, as rosbag2 writes it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OfferedQos {
    /// Reliable (else best effort).
    pub reliable: bool,
    /// Transient local (else volatile).
    pub transient_local: bool,
    /// KeepLast depth.
    pub depth: usize,
}

impl OfferedQos {
    /// The YAML list rosbag2 stores (integer enums as in `rmw_qos_profile_t`; infinite durations).
    pub fn yaml(&self) -> String {
        let inf = "\n    sec: 2147483647\n    nsec: 4294967295";
        format!(
            "- history: 1\n  depth: {}\n  reliability: {}\n  durability: {}\n  deadline:{inf}\n  lifespan:{inf}\n  liveliness: 1\n  liveliness_lease_duration:{inf}\n  avoid_ros_namespace_conventions: false",
            self.depth,
            if self.reliable { 1 } else { 2 },
            if self.transient_local { 1 } else { 2 },
        )
    }
}

struct Channel {
    id: u16,
    topic: String,
    type_name: String,
    qos: String,
    count: u64,
}

/// An open bag.
pub struct BagWriter {
    dir: PathBuf,
    file_name: String,
    mcap: mcap::Writer<BufWriter<File>>,
    schemas: BTreeMap<String, u16>,
    channels: Vec<Channel>,
    first_ns: Option<u64>,
    last_ns: u64,
}

#[derive(Serialize)]
struct Nanos {
    nanoseconds: u64,
}

#[derive(Serialize)]
struct SinceEpoch {
    nanoseconds_since_epoch: u64,
}

#[derive(Serialize)]
struct TopicMetadata {
    name: String,
    #[serde(rename = "type")]
    type_name: String,
    serialization_format: &'static str,
    offered_qos_profiles: String,
    type_description_hash: String,
}

#[derive(Serialize)]
struct TopicCount {
    topic_metadata: TopicMetadata,
    message_count: u64,
}

#[derive(Serialize)]
struct FileInfo {
    path: String,
    starting_time: SinceEpoch,
    duration: Nanos,
    message_count: u64,
}

#[derive(Serialize)]
struct Info {
    version: u32,
    storage_identifier: &'static str,
    duration: Nanos,
    starting_time: SinceEpoch,
    message_count: u64,
    topics_with_message_count: Vec<TopicCount>,
    compression_format: &'static str,
    compression_mode: &'static str,
    relative_file_paths: Vec<String>,
    files: Vec<FileInfo>,
    custom_data: BTreeMap<String, String>,
    ros_distro: &'static str,
}

#[derive(Serialize)]
struct Metadata {
    rosbag2_bagfile_information: Info,
}

impl BagWriter {
    /// Creates bag directory `dir` (it must not exist, or be empty) with `dir/<name>_0.mcap`,
    /// in chunks of about `chunk_bytes` (uncompressed).
    pub fn create(dir: &Path, chunk_bytes: u64) -> Result<Self> {
        if dir.exists()
            && std::fs::read_dir(dir)
                .with_context(|| format!("reading {}", dir.display()))?
                .next()
                .is_some()
        {
            bail!(
                "bag directory {} already exists and is not empty",
                dir.display()
            );
        }
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let base = dir.file_name().and_then(|n| n.to_str()).unwrap_or("bag");
        let file_name = format!("{base}_0.mcap");
        Self::create_in(dir, &dir.join(&file_name), &file_name, chunk_bytes)
    }

    /// A bag in existing directory `dir` whose metadata names `file_name`, written to `path`.
    fn create_in(dir: &Path, path: &Path, file_name: &str, chunk_bytes: u64) -> Result<Self> {
        let file = File::create(path).with_context(|| format!("creating {}", path.display()))?;
        let mcap = mcap::WriteOptions::new()
            .profile("ros2")
            .compression(None)
            .chunk_size(Some(chunk_bytes))
            .create(BufWriter::new(file))
            .with_context(|| format!("starting {}", path.display()))?;
        Ok(Self {
            dir: dir.to_path_buf(),
            file_name: file_name.to_string(),
            mcap,
            schemas: BTreeMap::new(),
            channels: Vec::new(),
            first_ns: None,
            last_ns: 0,
        })
    }

    /// Ends the current chunk and hands everything written so far to the operating system: a
    /// recorder killed after this loses nothing before it (`sarcoach-recorder --reindex`).
    pub fn flush(&mut self) -> Result<()> {
        self.mcap.flush().context("flushing the mcap file")
    }

    /// Adds topic `topic` (absolute name) of type `M`; returns its channel index.
    pub fn add_topic<M: Message>(&mut self, topic: &str, qos: OfferedQos) -> Result<usize> {
        self.add_channel(
            topic,
            &M::type_name(),
            bag_schema::<M>().as_bytes(),
            &qos.yaml(),
        )
    }

    /// Adds a channel of type `type_name` with schema text `schema` and offered QoS `qos` (the
    /// YAML rosbag2 stores); returns its index.
    fn add_channel(
        &mut self,
        topic: &str,
        type_name: &str,
        schema: &[u8],
        qos: &str,
    ) -> Result<usize> {
        let schema = match self.schemas.get(type_name) {
            Some(&id) => id,
            None => {
                let id = self
                    .mcap
                    .add_schema(type_name, "ros2msg", schema)
                    .with_context(|| format!("schema {type_name}"))?;
                self.schemas.insert(type_name.to_string(), id);
                id
            }
        };
        let metadata = BTreeMap::from([
            ("offered_qos_profiles".to_string(), qos.to_string()),
            ("topic_type_hash".to_string(), String::new()),
        ]);
        let id = self
            .mcap
            .add_channel(schema, topic, "cdr", &metadata)
            .with_context(|| format!("channel {topic}"))?;
        self.channels.push(Channel {
            id,
            topic: topic.to_string(),
            type_name: type_name.to_string(),
            qos: qos.to_string(),
            count: 0,
        });
        Ok(self.channels.len() - 1)
    }

    /// Writes one message (CDR with header, [`cdr_bytes`]) received at `time_ns` (ns since the epoch).
    pub fn write(&mut self, channel: usize, time_ns: u64, data: &[u8]) -> Result<()> {
        let c = self
            .channels
            .get_mut(channel)
            .with_context(|| format!("no channel {channel}"))?;
        let header = mcap::records::MessageHeader {
            channel_id: c.id,
            sequence: u32::try_from(c.count).unwrap_or(u32::MAX),
            log_time: time_ns,
            publish_time: time_ns,
        };
        self.mcap
            .write_to_known_channel(&header, data)
            .with_context(|| format!("writing a message of {}", c.topic))?;
        c.count += 1;
        self.first_ns = Some(self.first_ns.map_or(time_ns, |f| f.min(time_ns)));
        self.last_ns = self.last_ns.max(time_ns);
        Ok(())
    }

    /// Messages written so far.
    pub fn message_count(&self) -> u64 {
        self.channels.iter().map(|c| c.count).sum()
    }

    /// Finishes the `.mcap` (summary and footer) and writes `metadata.yaml`; returns the bag directory.
    pub fn finish(mut self) -> Result<PathBuf> {
        self.mcap.finish().context("finishing the mcap file")?;
        let start = self.first_ns.unwrap_or(0);
        let duration = self.last_ns.saturating_sub(start);
        let count = self.message_count();
        let info = Info {
            version: 9,
            storage_identifier: "mcap",
            duration: Nanos {
                nanoseconds: duration,
            },
            starting_time: SinceEpoch {
                nanoseconds_since_epoch: start,
            },
            message_count: count,
            topics_with_message_count: self
                .channels
                .iter()
                .map(|c| TopicCount {
                    topic_metadata: TopicMetadata {
                        name: c.topic.clone(),
                        type_name: c.type_name.clone(),
                        serialization_format: "cdr",
                        offered_qos_profiles: c.qos.clone(),
                        type_description_hash: String::new(),
                    },
                    message_count: c.count,
                })
                .collect(),
            compression_format: "",
            compression_mode: "",
            relative_file_paths: vec![self.file_name.clone()],
            files: vec![FileInfo {
                path: self.file_name.clone(),
                starting_time: SinceEpoch {
                    nanoseconds_since_epoch: start,
                },
                duration: Nanos {
                    nanoseconds: duration,
                },
                message_count: count,
            }],
            custom_data: BTreeMap::new(),
            ros_distro: "jazzy",
        };
        let path = self.dir.join("metadata.yaml");
        std::fs::write(
            &path,
            serde_yaml_ng::to_string(&Metadata {
                rosbag2_bagfile_information: info,
            })?,
        )
        .with_context(|| format!("writing {}", path.display()))?;
        Ok(self.dir)
    }
}

/// What [`reindex`] recovered.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Reindexed {
    /// The bag's `.mcap` file.
    pub file: PathBuf,
    /// Messages recovered, per topic.
    pub messages: BTreeMap<String, u64>,
    /// Whether the file was whole (it had its summary and footer).
    pub was_complete: bool,
    /// Why reading stopped before the end of the file, if it did: what follows (the chunk being
    /// written when the recorder died) is lost.
    pub stopped: Option<String>,
    /// Where the damaged original was kept.
    pub kept_original: Option<PathBuf>,
}

/// Rewrites bag directory `dir` from what its `.mcap` holds — the way `ros2 bag reindex` makes
/// a bag readable again, but also for a file cut short (a recorder killed with SIGKILL or by the
/// OOM killer writes no summary, no footer and no `metadata.yaml`): every message of every
/// complete chunk is kept, in order, with its schema, channel and QoS; the incomplete tail is
/// dropped and reported. A damaged original is kept beside as `<file>.damaged`.
pub fn reindex(dir: &Path) -> Result<Reindexed> {
    let mcaps: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("reading bag directory {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    let file = match mcaps.as_slice() {
        [one] => one.clone(),
        [] => bail!("{}: no .mcap file to reindex", dir.display()),
        many => bail!(
            "{}: {} .mcap files ({}); this recorder writes one per bag",
            dir.display(),
            many.len(),
            many.iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let file_name = file
        .file_name()
        .and_then(|n| n.to_str())
        .context("a bag file name that is not UTF-8")?
        .to_string();
    let bytes = std::fs::read(&file).with_context(|| format!("reading {}", file.display()))?;
    let was_complete = matches!(mcap::Summary::read(&bytes), Ok(Some(_)));
    let damaged = dir.join(format!("{file_name}.damaged"));
    if !was_complete && damaged.exists() {
        bail!(
            "{} exists already: move it away before reindexing again",
            damaged.display()
        );
    }
    let tmp = dir.join(format!(".{file_name}.reindexing"));
    let mut out = BagWriter::create_in(dir, &tmp, &file_name, DEFAULT_CHUNK_BYTES)?;
    let mut by_channel: BTreeMap<u16, usize> = BTreeMap::new();
    let mut messages: BTreeMap<String, u64> = BTreeMap::new();
    let mut stopped = None;
    let stream = mcap::MessageStream::new(&bytes)
        .with_context(|| format!("{}: not an MCAP file", file.display()))?;
    for m in stream {
        let m = match m {
            Ok(m) => m,
            Err(e) => {
                // The stream stops at the first record it cannot read: what follows is lost.
                stopped = Some(e.to_string());
                break;
            }
        };
        let c = &m.channel;
        let index = match by_channel.get(&c.id) {
            Some(&i) => i,
            None => {
                let (type_name, schema) = match &c.schema {
                    Some(s) => (s.name.clone(), s.data.to_vec()),
                    None => bail!(
                        "{}: channel {} has no schema",
                        file.display(),
                        crate::logline::quoted(&c.topic)
                    ),
                };
                let qos = c
                    .metadata
                    .get("offered_qos_profiles")
                    .cloned()
                    .unwrap_or_default();
                let i = out.add_channel(&c.topic, &type_name, &schema, &qos)?;
                by_channel.insert(c.id, i);
                i
            }
        };
        out.write(index, m.log_time, &m.data)?;
        *messages.entry(c.topic.clone()).or_default() += 1;
    }
    out.finish()?;
    let kept_original = if was_complete {
        None
    } else {
        std::fs::rename(&file, &damaged)
            .with_context(|| format!("keeping the original as {}", damaged.display()))?;
        Some(damaged)
    };
    std::fs::rename(&tmp, &file)
        .with_context(|| format!("moving {} to {}", tmp.display(), file.display()))?;
    Ok(Reindexed {
        file,
        messages,
        was_complete,
        stopped,
        kept_original,
    })
}

/// Chunk size of a rewritten bag.
const DEFAULT_CHUNK_BYTES: u64 = 1 << 20;

#[cfg(test)]
mod tests {
    use super::*;
    use sarcoach_msgs as msg;

    #[test]
    fn cdr_of_a_point_is_the_hand_layout() {
        // Encapsulation CDR_LE, then three little-endian float64.
        let b = cdr_bytes(&msg::Point {
            x: 1.0,
            y: -2.0,
            z: 0.5,
        })
        .unwrap();
        let mut want = vec![0u8, 1, 0, 0];
        for v in [1.0f64, -2.0, 0.5] {
            want.extend_from_slice(&v.to_le_bytes());
        }
        assert_eq!(b, want);
    }

    #[test]
    fn bag_round_trip_through_the_mcap_reader() {
        let dir = tempfile::tempdir().unwrap();
        let bag_dir = dir.path().join("b");
        let mut bag = BagWriter::create(&bag_dir, 4096).unwrap();
        let c = bag
            .add_topic::<msg::PointStamped>(
                "/target",
                OfferedQos {
                    reliable: false,
                    transient_local: false,
                    depth: 10,
                },
            )
            .unwrap();
        for i in 0..3u64 {
            let m = msg::PointStamped {
                point: msg::Point {
                    x: i as f64,
                    y: 0.0,
                    z: 0.0,
                },
                ..Default::default()
            };
            bag.write(c, 1_000 + i, &cdr_bytes(&m).unwrap()).unwrap();
        }
        let out = bag.finish().unwrap();
        let bytes = std::fs::read(out.join("b_0.mcap")).unwrap();
        let msgs: Vec<_> = mcap::MessageStream::new(&bytes)
            .unwrap()
            .map(|m| m.unwrap())
            .collect();
        assert_eq!(msgs.len(), 3);
        assert_eq!(msgs[2].channel.topic, "/target");
        let schema = msgs[0].channel.schema.as_ref().unwrap();
        assert_eq!(schema.name, "geometry_msgs/msg/PointStamped");
        assert!(String::from_utf8_lossy(&schema.data).contains("MSG: std_msgs/Header"));
        let meta = std::fs::read_to_string(out.join("metadata.yaml")).unwrap();
        assert!(
            meta.contains("version: 9")
                && meta.contains("message_count: 3")
                && meta.contains("storage_identifier: mcap")
        );
        assert!(
            BagWriter::create(&out, 4096).is_err(),
            "an existing bag is not overwritten"
        );
    }

    /// A bag cut off mid-chunk (what SIGKILL leaves: no summary, no footer, no metadata.yaml)
    /// is rewritten from its complete chunks: the messages flushed before the cut, all of them,
    /// in order and byte for byte; the file and metadata read back with the seeking reader.
    #[test]
    fn reindex_recovers_every_flushed_message_of_a_cut_bag() {
        let dir = tempfile::tempdir().unwrap();
        let bag_dir = dir.path().join("b");
        let mut bag = BagWriter::create(&bag_dir, 1 << 20).unwrap();
        let qos = OfferedQos {
            reliable: true,
            transient_local: false,
            depth: 10,
        };
        let (a, b) = (
            bag.add_topic::<msg::PointStamped>("/target", qos).unwrap(),
            bag.add_topic::<msg::Point>("/p", qos).unwrap(),
        );
        let payload = |i: u64| {
            cdr_bytes(&msg::Point {
                x: i as f64,
                y: 1.0,
                z: 2.0,
            })
            .unwrap()
        };
        for i in 0..40u64 {
            bag.write(if i % 2 == 0 { a } else { b }, 1_000 + i, &payload(i))
                .unwrap();
            if i == 24 {
                bag.flush().unwrap();
            }
        }
        // Kill: whatever the writer holds after the flush (messages 25..40) never reaches the file.
        std::mem::forget(bag);
        let path = bag_dir.join("b_0.mcap");
        let cut = std::fs::read(&path).unwrap();
        assert!(
            mcap::Summary::read(&cut)
                .map(|s| s.is_none())
                .unwrap_or(true),
            "a cut file has no summary"
        );
        assert!(!bag_dir.join("metadata.yaml").exists());

        let r = reindex(&bag_dir).unwrap();
        assert!(!r.was_complete);
        assert_eq!(
            r.messages,
            BTreeMap::from([("/target".to_string(), 13), ("/p".to_string(), 12)])
        );
        assert_eq!(
            r.kept_original.as_deref(),
            Some(bag_dir.join("b_0.mcap.damaged").as_path())
        );
        assert_eq!(
            std::fs::read(bag_dir.join("b_0.mcap.damaged")).unwrap(),
            cut
        );
        let fixed = std::fs::read(&path).unwrap();
        assert!(
            mcap::Summary::read(&fixed).unwrap().is_some(),
            "the rewritten file has its summary"
        );
        let back: Vec<_> = mcap::MessageStream::new(&fixed)
            .unwrap()
            .map(|m| m.unwrap())
            .collect();
        assert_eq!(back.len(), 25);
        for (i, m) in back.iter().enumerate() {
            assert_eq!(m.log_time, 1_000 + i as u64);
            assert_eq!(&*m.data, payload(i as u64).as_slice());
            assert_eq!(m.channel.topic, if i % 2 == 0 { "/target" } else { "/p" });
        }
        let meta = std::fs::read_to_string(bag_dir.join("metadata.yaml")).unwrap();
        assert!(
            meta.contains("message_count: 25") && meta.contains("b_0.mcap"),
            "{meta}"
        );
        // A second reindex of the now whole bag changes nothing and keeps no copy.
        let again = reindex(&bag_dir).unwrap();
        assert!(again.was_complete && again.kept_original.is_none() && again.stopped.is_none());
        assert_eq!(again.messages, r.messages);
    }
}
