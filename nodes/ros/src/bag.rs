//! rosbag2 bags with MCAP storage, as `ros2 bag record -s mcap` writes them: header profile
//! `ros2`; one `ros2msg` schema per type holding the full text of the type and of every nested
//! type; channels with `cdr` encoding and the `offered_qos_profiles` / `topic_type_hash` metadata;
//! messages as CDR with the 4-byte encapsulation header; and `metadata.yaml` (version 9) beside
//! the `.mcap`, whose QoS text is the channel's (../shared/notes/dds.md lists what readers need).

use anyhow::{bail, Context, Result};
use sarcoach_msgs::{bag_schema, Message};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// CDR little-endian with the encapsulation header `00 01 00 00`, as DDS sends it.
pub fn cdr_bytes<M: Serialize>(m: &M) -> Result<Vec<u8>> {
    let body = cdr_encoding::to_vec::<M, byteorder::LittleEndian>(m).context("CDR serialisation")?;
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
    /// Creates bag directory `dir` (it must not exist, or be empty) with `dir/<name>_0.mcap`.
    pub fn create(dir: &Path) -> Result<Self> {
        if dir.exists() && std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))?.next().is_some() {
            bail!("bag directory {} already exists and is not empty", dir.display());
        }
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let base = dir.file_name().and_then(|n| n.to_str()).unwrap_or("bag");
        let file_name = format!("{base}_0.mcap");
        let path = dir.join(&file_name);
        let file = File::create(&path).with_context(|| format!("creating {}", path.display()))?;
        let mcap = mcap::WriteOptions::new()
            .profile("ros2")
            .compression(None)
            .create(BufWriter::new(file))
            .with_context(|| format!("starting {}", path.display()))?;
        Ok(Self { dir: dir.to_path_buf(), file_name, mcap, schemas: BTreeMap::new(), channels: Vec::new(), first_ns: None, last_ns: 0 })
    }

    /// Adds topic `topic` (absolute name) of type `M`; returns its channel index.
    pub fn add_topic<M: Message>(&mut self, topic: &str, qos: OfferedQos) -> Result<usize> {
        let type_name = M::type_name();
        let schema = match self.schemas.get(&type_name) {
            Some(&id) => id,
            None => {
                let id = self.mcap.add_schema(&type_name, "ros2msg", bag_schema::<M>().as_bytes()).with_context(|| format!("schema {type_name}"))?;
                self.schemas.insert(type_name.clone(), id);
                id
            }
        };
        let qos = qos.yaml();
        let metadata = BTreeMap::from([("offered_qos_profiles".to_string(), qos.clone()), ("topic_type_hash".to_string(), String::new())]);
        let id = self.mcap.add_channel(schema, topic, "cdr", &metadata).with_context(|| format!("channel {topic}"))?;
        self.channels.push(Channel { id, topic: topic.to_string(), type_name, qos, count: 0 });
        Ok(self.channels.len() - 1)
    }

    /// Writes one message (CDR with header, [`cdr_bytes`]) received at `time_ns` (ns since the epoch).
    pub fn write(&mut self, channel: usize, time_ns: u64, data: &[u8]) -> Result<()> {
        let c = self.channels.get_mut(channel).with_context(|| format!("no channel {channel}"))?;
        let header = mcap::records::MessageHeader { channel_id: c.id, sequence: u32::try_from(c.count).unwrap_or(u32::MAX), log_time: time_ns, publish_time: time_ns };
        self.mcap.write_to_known_channel(&header, data).with_context(|| format!("writing a message of {}", c.topic))?;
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
            duration: Nanos { nanoseconds: duration },
            starting_time: SinceEpoch { nanoseconds_since_epoch: start },
            message_count: count,
            topics_with_message_count: self
                .channels
                .iter()
                .map(|c| TopicCount {
                    topic_metadata: TopicMetadata { name: c.topic.clone(), type_name: c.type_name.clone(), serialization_format: "cdr", offered_qos_profiles: c.qos.clone(), type_description_hash: String::new() },
                    message_count: c.count,
                })
                .collect(),
            compression_format: "",
            compression_mode: "",
            relative_file_paths: vec![self.file_name.clone()],
            files: vec![FileInfo { path: self.file_name.clone(), starting_time: SinceEpoch { nanoseconds_since_epoch: start }, duration: Nanos { nanoseconds: duration }, message_count: count }],
            custom_data: BTreeMap::new(),
            ros_distro: "jazzy",
        };
        let path = self.dir.join("metadata.yaml");
        std::fs::write(&path, serde_yaml_ng::to_string(&Metadata { rosbag2_bagfile_information: info })?).with_context(|| format!("writing {}", path.display()))?;
        Ok(self.dir)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sarcoach_msgs as msg;

    #[test]
    fn cdr_of_a_point_is_the_hand_layout() {
        // Encapsulation CDR_LE, then three little-endian float64.
        let b = cdr_bytes(&msg::Point { x: 1.0, y: -2.0, z: 0.5 }).unwrap();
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
        let mut bag = BagWriter::create(&bag_dir).unwrap();
        let c = bag.add_topic::<msg::PointStamped>("/target", OfferedQos { reliable: false, transient_local: false, depth: 10 }).unwrap();
        for i in 0..3u64 {
            let m = msg::PointStamped { point: msg::Point { x: i as f64, y: 0.0, z: 0.0 }, ..Default::default() };
            bag.write(c, 1_000 + i, &cdr_bytes(&m).unwrap()).unwrap();
        }
        let out = bag.finish().unwrap();
        let bytes = std::fs::read(out.join("b_0.mcap")).unwrap();
        let msgs: Vec<_> = mcap::MessageStream::new(&bytes).unwrap().map(|m| m.unwrap()).collect();
        assert_eq!(msgs.len(), 3);
        assert_eq!(msgs[2].channel.topic, "/target");
        let schema = msgs[0].channel.schema.as_ref().unwrap();
        assert_eq!(schema.name, "geometry_msgs/msg/PointStamped");
        assert!(String::from_utf8_lossy(&schema.data).contains("MSG: std_msgs/Header"));
        let meta = std::fs::read_to_string(out.join("metadata.yaml")).unwrap();
        assert!(meta.contains("version: 9") && meta.contains("message_count: 3") && meta.contains("storage_identifier: mcap"));
        assert!(BagWriter::create(&out).is_err(), "an existing bag is not overwritten");
    }
}
