"""An independent DDS peer (Eclipse Cyclone DDS, pip `cyclonedds`) for the interoperability test,
and the ROS 2 message types (IDL dataclasses) the Cyclone test scripts share.

On the domain of ROS_DOMAIN_ID, it subscribes to rt/scan and rt/odom with the ROS 2 type names, answers each step with a
geometry_msgs/TwistStamped on rt/cmd_vel (frame base_link: forward at SPEED m/s, no turn),
stamped like the step, so that the sarcoach simulator in lockstep advances; after STEPS steps it
prints one JSON object with what it received and exits.

The first command has frame_id `odom`, which the simulator must reject (one log line, hold).

usage: cyclone_peer.py STEPS SPEED [SECONDS]   (gives up after SECONDS, default 60)

With `forge SETS`: waits for one complete step of the graph (scan, odom, battery, mission with one
stamp), then republishes it SETS times stamped far ahead (sec 1000000, 1000001, …), one set every
0.2 s — well-formed messages from a foreign participant; prints how many it sent.

With `dead SAMPLES`: a reliable reader of mission, advice, cmd_vel and tf that reads SAMPLES of each,
prints the counts as JSON and then waits, reading nothing, to be killed.

With `bad SECONDS BAD_HZ SPEED` (a realtime simulator): for SECONDS, a bad publisher at BAD_HZ
(frame_id: a newline, a forged log line, then 60 kB) beside a good one at 20 Hz (frame base_link,
forward at SPEED); prints the distance the vehicle's odometry travelled.
"""
import json
import os
import sys
import time
from dataclasses import dataclass

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import array, float32, float64, int32, sequence, uint8, uint32
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class LaserScan(IdlStruct, typename="sensor_msgs::msg::dds_::LaserScan_"):
    header: Header
    angle_min: float32
    angle_max: float32
    angle_increment: float32
    time_increment: float32
    scan_time: float32
    range_min: float32
    range_max: float32
    ranges: sequence[float32]
    intensities: sequence[float32]


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64
    y: float64
    z: float64


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64
    y: float64
    z: float64
    w: float64


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point
    orientation: Quaternion


@dataclass
class PoseWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovariance_"):
    pose: Pose
    covariance: array[float64, 36]


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64
    y: float64
    z: float64


@dataclass
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: Vector3
    angular: Vector3


@dataclass
class TwistWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::TwistWithCovariance_"):
    twist: Twist
    covariance: array[float64, 36]


@dataclass
class Odometry(IdlStruct, typename="nav_msgs::msg::dds_::Odometry_"):
    header: Header
    child_frame_id: str
    pose: PoseWithCovariance
    twist: TwistWithCovariance


@dataclass
class TwistStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TwistStamped_"):
    header: Header
    twist: Twist


@dataclass
class BatteryState(IdlStruct, typename="sensor_msgs::msg::dds_::BatteryState_"):
    header: Header
    voltage: float32
    temperature: float32
    current: float32
    charge: float32
    capacity: float32
    design_capacity: float32
    percentage: float32
    power_supply_status: uint8
    power_supply_health: uint8
    power_supply_technology: uint8
    present: bool
    cell_voltage: sequence[float32]
    cell_temperature: sequence[float32]
    location: str
    serial_number: str


@dataclass
class MissionState(IdlStruct, typename="sarcoach_msgs::msg::dds_::MissionState_"):
    header: Header
    episode: uint32
    step: uint32
    goals: sequence[Point]
    visited: sequence[bool]
    terminal: Point
    has_target: bool
    target: Point
    outcome: uint8
    episode_return: float64
    reward: float64
    terminated: bool
    truncated: bool
    held: bool
    executed_stamp: Time
    executed: Twist


@dataclass
class Transform(IdlStruct, typename="geometry_msgs::msg::dds_::Transform_"):
    translation: Vector3
    rotation: Quaternion


@dataclass
class TransformStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TransformStamped_"):
    header: Header
    child_frame_id: str
    transform: Transform


@dataclass
class TFMessage(IdlStruct, typename="tf2_msgs::msg::dds_::TFMessage_"):
    transforms: sequence[TransformStamped]


@dataclass
class Advice(IdlStruct, typename="sarcoach_msgs::msg::dds_::Advice_"):
    header: Header
    step: uint32
    regime: uint8
    d_min: float64
    advised_heading: float64
    speed_cap: float64
    sector_half_width: float64
    active_goal: Point
    recommended: sequence[uint8]
    avoided: sequence[uint8]
    w_avoid: float64
    w_rec: float64
    w_exp: float64
    nearest_bearing: float64
    goal_bearing: float64
    goal_distance: float64
    free_heading: float64
    repulsive_heading: float64
    discrete_speed_cap: float64
    active_goal_index: int32
    goal_switched: bool
    r_stop: float64
    clearance_window_half_width: float64
    swept_radius: float64
    risk: float64


def graph_qos_and_participant():
    """The graph's QoS (sensors best effort, commands reliable; XCDR1 like rustdds) and a
    participant on ROS_DOMAIN_ID."""
    xcdr1 = Policy.DataRepresentation(use_cdrv0_representation=True)
    sensor = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(1000), xcdr1)
    reliable = Qos(Policy.Reliability.Reliable(max_blocking_time=1_000_000_000), Policy.History.KeepLast(1000), xcdr1)
    return sensor, reliable, DomainParticipant(int(os.environ.get("ROS_DOMAIN_ID", "0")))


def bad(seconds, bad_hz, speed):
    sensor, reliable, dp = graph_qos_and_participant()
    odoms = DataReader(dp, Topic(dp, "rt/odom", Odometry), qos=sensor)
    topic = Topic(dp, "rt/cmd_vel", TwistStamped)
    good_w, bad_w = DataWriter(dp, topic, qos=reliable), DataWriter(dp, topic, qos=reliable)
    forged = "x\n2026-01-01T00:00:00.000000Z  INFO FORGED LINE\n" + "A" * 60_000
    # wait for the simulator's odometry before the clock starts
    t_end = time.time() + 20
    while time.time() < t_end and not odoms.take(N=100):
        time.sleep(0.01)
    start = time.time()
    next_good, next_bad, last, path, n = start, start, None, 0.0, 0
    while time.time() - start < seconds:
        now = time.time()
        if now >= next_good:
            good_w.write(TwistStamped(Header(Time(0, 0), "base_link"), Twist(Vector3(speed, 0.0, 0.0), Vector3(0.0, 0.0, 0.0))))
            next_good += 0.05
        if now >= next_bad:
            bad_w.write(TwistStamped(Header(Time(0, 0), forged), Twist(Vector3(speed, 0.0, 0.0), Vector3(0.0, 0.0, 0.0))))
            next_bad += 1.0 / bad_hz
        for o in odoms.take(N=100):
            if isinstance(o, Odometry):
                p = o.pose.pose.position
                if last is not None:
                    step = ((p.x - last[0]) ** 2 + (p.y - last[1]) ** 2) ** 0.5
                    path += step if step < 5.0 else 0.0  # a reset jumps
                last, n = (p.x, p.y), n + 1
        time.sleep(0.001)
    print(json.dumps({"path": path, "odom": n}))


def forge(sets):
    sensor, reliable, dp = graph_qos_and_participant()
    topics = [("rt/scan", LaserScan, sensor), ("rt/odom", Odometry, sensor), ("rt/battery", BatteryState, sensor), ("rt/mission", MissionState, reliable)]
    readers = [DataReader(dp, Topic(dp, name, cls), qos=q) for name, cls, q in topics]
    writers = [DataWriter(dp, Topic(dp, name, cls), qos=q) for name, cls, q in topics]
    seen = [{} for _ in topics]
    step = None
    deadline = time.time() + 30
    while step is None and time.time() < deadline:
        for r, cls, got in zip(readers, [t[1] for t in topics], seen):
            for m in r.take(N=100):
                if isinstance(m, cls):
                    got[(m.header.stamp.sec, m.header.stamp.nanosec)] = m
        common = set(seen[0]).intersection(*seen[1:])
        if common:
            step = [got[min(common)] for got in seen]
        time.sleep(0.002)
    sent = 0
    for i in range(sets if step else 0):
        for w, m in zip(writers, step):
            m.header.stamp = Time(1_000_000 + i, 0)
            w.write(m)
        sent += 1
        time.sleep(0.2)
    print(json.dumps({"sets": sent}))


def dead(samples):
    """Reads the graph's reliable per-step topics reliably until it has SAMPLES of each, prints
    how many it read, then reads no more and waits to be killed: a SIGKILL leaves the graph a
    matched reliable reader that never acknowledges again, for as long as this participant's
    announced lease (the Cyclone configuration's)."""
    _, reliable, dp = graph_qos_and_participant()
    topics = [("rt/mission", MissionState), ("rt/advice", Advice), ("rt/cmd_vel", TwistStamped), ("rt/tf", TFMessage)]
    readers = [DataReader(dp, Topic(dp, name, cls), qos=reliable) for name, cls in topics]
    got = [0] * len(readers)
    deadline = time.time() + 60
    while min(got) < samples and time.time() < deadline:
        for i, r in enumerate(readers):
            got[i] += len(r.take(N=100))
        time.sleep(0.002)
    print(json.dumps({name: n for (name, _), n in zip(topics, got)}), flush=True)
    while True:
        time.sleep(1)


def main():
    if sys.argv[1] == "dead":
        return dead(int(sys.argv[2]))
    if sys.argv[1] == "forge":
        return forge(int(sys.argv[2]))
    if sys.argv[1] == "bad":
        return bad(float(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4]))
    steps, speed = int(sys.argv[1]), float(sys.argv[2])
    seconds = float(sys.argv[3]) if len(sys.argv) > 3 else 60.0
    sensor, reliable, dp = graph_qos_and_participant()
    scans = DataReader(dp, Topic(dp, "rt/scan", LaserScan), qos=sensor)
    odoms = DataReader(dp, Topic(dp, "rt/odom", Odometry), qos=sensor)
    cmds = DataWriter(dp, Topic(dp, "rt/cmd_vel", TwistStamped), qos=reliable)
    seen_scan, seen_odom, answered = {}, {}, set()
    deadline = time.time() + seconds
    while len(answered) < steps and time.time() < deadline:
        for s in scans.take(N=100):
            if isinstance(s, LaserScan):
                seen_scan[(s.header.stamp.sec, s.header.stamp.nanosec)] = len(s.ranges)
        for o in odoms.take(N=100):
            if isinstance(o, Odometry):
                p, t = o.pose.pose.position, o.twist.twist.linear
                seen_odom[(o.header.stamp.sec, o.header.stamp.nanosec)] = [p.x, p.y, t.x]
        for k in sorted(set(seen_scan) & set(seen_odom)):
            if k not in answered:
                frame = "odom" if not answered else "base_link"
                cmds.write(TwistStamped(Header(Time(k[0], k[1]), frame), Twist(Vector3(speed, 0.0, 0.0), Vector3(0.0, 0.0, 0.0))))
                answered.add(k)
        time.sleep(0.002)
    keys = sorted(set(seen_scan) & set(seen_odom))
    print(json.dumps({
        "steps": [[k[0], k[1], seen_scan[k]] + seen_odom[k] for k in keys],
        "answered": len(answered),
    }))


if __name__ == "__main__":
    main()
