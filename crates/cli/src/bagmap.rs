//! One episode of a recorded bag (`sarcoach-recorder`, `record.sh`, or `ros2 bag record -s mcap`
//! of the graph's topics), read back for `sarcoach map --bag`: the map, the vehicle's path in the
//! map frame with the advisor's regime along it, the goals and terminal (or the target's path)
//! and the outcome, as the bag holds them.
//!
//! Topics (under `--ns`): `map` (nav_msgs/OccupancyGrid), `odom` (nav_msgs/Odometry, placed in
//! the map by `tf_static`'s `map` → `odom`, identity when the bag has none), `mission`
//! (sarcoach_msgs/MissionState: which steps belong to the episode, by stamp), `advice`
//! (sarcoach_msgs/Advice: the regime in force at each odometry sample, the newest advice stamped
//! at or before it). A step the simulator republished is taken once.

use anyhow::{Context, Result, bail};
use sarcoach_core::pose::Pose2;
use sarcoach_msgs::{self as msg, Message};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// An occupancy grid as the bag's `map` gives it.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// Cells along x and y.
    pub width: usize,
    /// Cells along y.
    pub height: usize,
    /// Cell side, m.
    pub resolution: f64,
    /// Map-frame position of the corner of cell (0, 0), m.
    pub origin: (f64, f64),
    /// Row-major (y then x) occupancy: ROS values ≥ 50 are occupied (−1, unknown, is not).
    pub occupied: Vec<bool>,
}

/// One episode of a bag.
#[derive(Debug, Clone, PartialEq)]
pub struct BagEpisode {
    /// Episode number (MissionState.episode).
    pub episode: u32,
    /// Every episode the bag holds, in order.
    pub episodes: Vec<u32>,
    /// The map, if the bag has one.
    pub grid: Option<Grid>,
    /// The vehicle's position in the map frame at each distinct odometry stamp of the episode.
    pub path: Vec<(f64, f64)>,
    /// `Advice.regime` in force at each point of `path` (None before the first advice).
    pub regimes: Vec<Option<u8>>,
    /// Delivery goals and whether each was visited at the episode's last state.
    pub goals: Vec<((f64, f64), bool)>,
    /// The terminal destination (multi-goal episodes).
    pub terminal: Option<(f64, f64)>,
    /// The target's positions, one per distinct mission state (moving-target episodes).
    pub target_path: Vec<(f64, f64)>,
    /// `MissionState.outcome` of the last state (0: the bag ends while it runs).
    pub outcome: u8,
    /// Step of the last state.
    pub steps: u32,
    /// Undiscounted return at the last state.
    pub ret: f64,
}

/// Decodes one CDR payload with its 4-byte encapsulation header (CDR_LE or CDR_BE).
pub fn decode<M: Message>(data: &[u8]) -> Result<M> {
    let (header, body) = data.split_at_checked(4).with_context(|| {
        format!(
            "{}: a payload of {} bytes, shorter than its header",
            M::type_name(),
            data.len()
        )
    })?;
    let decoded = match header[..2] {
        [0, 1] => cdr_encoding::from_bytes::<M, byteorder::LittleEndian>(body),
        [0, 0] => cdr_encoding::from_bytes::<M, byteorder::BigEndian>(body),
        _ => bail!(
            "{}: encapsulation {:02x}{:02x} is not plain CDR",
            M::type_name(),
            header[0],
            header[1]
        ),
    };
    decoded
        .map(|(m, _)| m)
        .with_context(|| format!("decoding a {}", M::type_name()))
}

fn stamp_ns(t: &msg::Time) -> i64 {
    i64::from(t.sec) * 1_000_000_000 + i64::from(t.nanosec)
}

/// The one `.mcap` file of a bag directory (or the file itself).
fn mcap_file(bag: &Path) -> Result<PathBuf> {
    if bag.is_file() {
        return Ok(bag.to_path_buf());
    }
    let entries = std::fs::read_dir(bag)
        .with_context(|| format!("--bag {}: not a bag directory", bag.display()))?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    files.sort();
    match files.as_slice() {
        [one] => Ok(one.clone()),
        [] => bail!("--bag {}: no .mcap file in it", bag.display()),
        many => bail!(
            "--bag {}: {} .mcap files; name one",
            bag.display(),
            many.len()
        ),
    }
}

/// Reads `episode` (default: the first in the bag) of the bag at `bag`, topics under `ns` ("" or
/// "/uav1").
pub fn read(bag: &Path, episode: Option<u32>, ns: &str) -> Result<BagEpisode> {
    let file = mcap_file(bag)?;
    let bytes = std::fs::read(&file).with_context(|| format!("reading {}", file.display()))?;
    let topic = |t: &str| format!("{ns}/{t}");
    let (t_map, t_odom, t_mission, t_advice, t_static) = (
        topic("map"),
        topic("odom"),
        topic("mission"),
        topic("advice"),
        topic("tf_static"),
    );
    let mut grid = None;
    let mut odom: BTreeMap<i64, (f64, f64)> = BTreeMap::new();
    let mut advice: BTreeMap<i64, u8> = BTreeMap::new();
    let mut missions: Vec<msg::MissionState> = Vec::new();
    let mut map_odom = Pose2::IDENTITY;
    let stream = mcap::MessageStream::new(&bytes)
        .with_context(|| format!("{}: not an MCAP file", file.display()))?;
    for m in stream {
        let m = m.with_context(|| format!("{}: unreadable after this point (a killed recorder's bag: run `sarcoach-recorder --reindex {}` first)", file.display(), bag.display()))?;
        let name = m.channel.topic.as_str();
        let schema = m.channel.schema.as_ref().map_or("", |s| s.name.as_str());
        let want = |ty: String| -> Result<()> {
            if schema != ty {
                bail!(
                    "{}: topic {name} holds {schema:?}, not {ty}",
                    file.display()
                );
            }
            Ok(())
        };
        if name == t_map {
            want(msg::OccupancyGrid::type_name())?;
            let g: msg::OccupancyGrid = decode(&m.data)?;
            let (w, h) = (g.info.width as usize, g.info.height as usize);
            if g.data.len() != w * h {
                bail!(
                    "{}: map of {w} × {h} cells with {} values",
                    file.display(),
                    g.data.len()
                );
            }
            let o = &g.info.origin.position;
            grid = Some(Grid {
                width: w,
                height: h,
                resolution: f64::from(g.info.resolution),
                origin: (o.x, o.y),
                occupied: g.data.iter().map(|&v| v >= 50).collect(),
            });
        } else if name == t_static {
            want(msg::TFMessage::type_name())?;
            let tf: msg::TFMessage = decode(&m.data)?;
            for t in tf
                .transforms
                .iter()
                .filter(|t| t.header.frame_id == "map" && t.child_frame_id == "odom")
            {
                map_odom = Pose2 {
                    x: t.transform.translation.x,
                    y: t.transform.translation.y,
                    yaw: t.transform.rotation.yaw(),
                };
            }
        } else if name == t_odom {
            want(msg::Odometry::type_name())?;
            let o: msg::Odometry = decode(&m.data)?;
            let p = &o.pose.pose.position;
            odom.entry(stamp_ns(&o.header.stamp)).or_insert((p.x, p.y));
        } else if name == t_advice {
            want(msg::Advice::type_name())?;
            let a: msg::Advice = decode(&m.data)?;
            advice.entry(stamp_ns(&a.header.stamp)).or_insert(a.regime);
        } else if name == t_mission {
            want(msg::MissionState::type_name())?;
            missions.push(decode(&m.data)?);
        }
    }
    let mut episodes: Vec<u32> = Vec::new();
    for s in &missions {
        if !episodes.contains(&s.episode) {
            episodes.push(s.episode);
        }
    }
    let Some(&first) = episodes.first() else {
        bail!(
            "{}: no {t_mission} messages: nothing says which steps form an episode",
            file.display()
        )
    };
    let e = episode.unwrap_or(first);
    let mut states: BTreeMap<i64, &msg::MissionState> = BTreeMap::new();
    for s in missions.iter().filter(|s| s.episode == e) {
        states.entry(stamp_ns(&s.header.stamp)).or_insert(s);
    }
    let (Some((&t0, _)), Some((&t1, last))) = (states.first_key_value(), states.last_key_value())
    else {
        bail!(
            "{}: no episode {e} (the bag holds {})",
            file.display(),
            episodes
                .iter()
                .map(u32::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        )
    };
    let points: Vec<(i64, (f64, f64))> = odom
        .range(t0..=t1)
        .map(|(&t, &(x, y))| (t, map_odom.apply(x, y)))
        .collect();
    let regimes = points
        .iter()
        .map(|(t, _)| advice.range(..=*t).next_back().map(|(_, &r)| r))
        .collect();
    let target_path = if last.has_target {
        states.values().map(|s| (s.target.x, s.target.y)).collect()
    } else {
        Vec::new()
    };
    Ok(BagEpisode {
        episode: e,
        episodes,
        grid,
        path: points.into_iter().map(|(_, p)| p).collect(),
        regimes,
        goals: last
            .goals
            .iter()
            .enumerate()
            .map(|(k, g)| ((g.x, g.y), last.visited.get(k).copied().unwrap_or(false)))
            .collect(),
        terminal: (!last.has_target).then_some((last.terminal.x, last.terminal.y)),
        target_path,
        outcome: last.outcome,
        steps: last.step,
        ret: last.episode_return,
    })
}

/// The name of a MissionState outcome code.
pub fn outcome_name(code: u8) -> &'static str {
    match code {
        msg::MissionState::RUNNING => "running (the bag ends)",
        msg::MissionState::SUCCESS => "Success",
        msg::MissionState::COLLISION => "Collision",
        msg::MissionState::BATTERY_DEPLETED => "BatteryDepleted",
        msg::MissionState::TIMEOUT => "Timeout",
        _ => "unknown",
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn payloads_decode_in_either_byte_order_and_bad_ones_are_named() {
        let t = msg::Time {
            sec: 7,
            nanosec: 250,
        };
        // builtin_interfaces/Time by hand: int32 sec, uint32 nanosec after the 4-byte header.
        let le = [0u8, 1, 0, 0, 7, 0, 0, 0, 250, 0, 0, 0];
        let be = [0u8, 0, 0, 0, 0, 0, 0, 7, 0, 0, 0, 250];
        assert_eq!(decode::<msg::Time>(&le).unwrap(), t);
        assert_eq!(decode::<msg::Time>(&be).unwrap(), t);
        let short = format!("{:#}", decode::<msg::Time>(&le[..3]).unwrap_err());
        assert!(
            short.contains("builtin_interfaces/msg/Time") && short.contains("3 bytes"),
            "{short}"
        );
        let xcdr = format!(
            "{:#}",
            decode::<msg::Time>(&[0, 7, 0, 0, 7, 0, 0, 0, 250, 0, 0, 0]).unwrap_err()
        );
        assert!(xcdr.contains("not plain CDR"), "{xcdr}");
        assert!(decode::<msg::Time>(&le[..8]).is_err(), "a truncated body");
    }

    #[test]
    fn a_directory_without_a_bag_is_named() {
        let d = tempfile::tempdir().unwrap();
        let e = format!("{:#}", read(d.path(), None, "").unwrap_err());
        assert!(e.contains("no .mcap file"), "{e}");
    }
}
