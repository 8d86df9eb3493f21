"""A vehicle that is not our simulator, on Eclipse Cyclone DDS (pip `cyclonedds`).

It flies a point-mass UAV in an obstacle-free world at RATE Hz, the way a real vehicle's drivers
would publish it: a 720-ray LiDAR with a 270° field of view (rays beyond 8 m read +inf, every
7th ray NaN) in frame `laser`, mounted 0.1 m ahead of the body and turned 45°; odometry in
`odom`, whose frame sits at (3, −2), turned 30°, in the map (tf_static `map` → `odom`); a battery
draining slowly; each topic stamped by the wall clock as it goes out. It integrates the newest
`cmd_vel` (`base_link`: forward speed and yaw rate; `map`: world velocity), holds after 0.25 s
without one, and stops when `mission` says the mission is over (or after SECONDS). Prints one
JSON object: the final outcome code, the map pose, how many commands and steps it saw.

usage: foreign_vehicle.py START_X START_Y RATE SECONDS [JUMP_AFTER_S JUMP_BY_S]

With JUMP_AFTER_S and JUMP_BY_S its clock jumps by JUMP_BY_S seconds (negative: back) once
JUMP_AFTER_S seconds have passed: every later stamp carries the jump, as after an NTP or GPS time
correction on the vehicle.
"""
import json
import math
import sys
import time

from cyclonedds.core import Policy, Qos
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

from cyclone_peer import (BatteryState, Header, LaserScan, MissionState, Odometry, Point, Pose, PoseWithCovariance, Quaternion, TFMessage, Time,
                          Transform, TransformStamped, Twist, TwistStamped, TwistWithCovariance, Vector3, graph_qos_and_participant)


ODOM_IN_MAP = (3.0, -2.0, math.radians(30.0))
LASER_ON_BODY = (0.1, 0.0, math.radians(45.0))
RAYS, FOV = 720, math.radians(270.0)


CLOCK_OFFSET = [0.0]


def now():
    t = time.time() + CLOCK_OFFSET[0]
    return Time(int(t), int((t - int(t)) * 1e9))


def quat(yaw):
    return Quaternion(0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


def transform(parent, child, pose):
    x, y, yaw = pose
    return TransformStamped(Header(now(), parent), child, Transform(Vector3(x, y, 0.0), quat(yaw)))


def in_odom(x, y, yaw):
    """The map pose (x, y, yaw) in the odometry frame: R(−θ)·(p − t)."""
    tx, ty, th = ODOM_IN_MAP
    dx, dy = x - tx, y - ty
    return math.cos(th) * dx + math.sin(th) * dy, -math.sin(th) * dx + math.cos(th) * dy, yaw - th


def main():
    x, y, rate, seconds = float(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
    jump_after, jump_by = (float(sys.argv[5]), float(sys.argv[6])) if len(sys.argv) > 6 else (math.inf, 0.0)
    judged_after_jump = 0
    yaw, battery, dt = 0.0, 1.0, 1.0 / rate
    sensor, reliable, dp = graph_qos_and_participant()
    latched = Qos(Policy.Reliability.Reliable(max_blocking_time=1_000_000_000), Policy.Durability.TransientLocal, Policy.History.KeepLast(1),
                  Policy.DataRepresentation(use_cdrv0_representation=True))
    scan_w = DataWriter(dp, Topic(dp, "rt/scan", LaserScan), qos=sensor)
    odom_w = DataWriter(dp, Topic(dp, "rt/odom", Odometry), qos=sensor)
    battery_w = DataWriter(dp, Topic(dp, "rt/battery", BatteryState), qos=sensor)
    static_w = DataWriter(dp, Topic(dp, "rt/tf_static", TFMessage), qos=latched)
    cmds = DataReader(dp, Topic(dp, "rt/cmd_vel", TwistStamped), qos=reliable)
    missions = DataReader(dp, Topic(dp, "rt/mission", MissionState), qos=reliable)
    static_w.write(TFMessage([transform("map", "odom", ODOM_IN_MAP), transform("base_link", "laser", LASER_ON_BODY)]))
    latest, latest_at, n_cmds, steps, outcome, judged = None, 0.0, 0, 0, 0, 0
    ranges = [math.nan if i % 7 == 3 else math.inf for i in range(RAYS)]
    start, tick = time.time(), time.time()
    while time.time() - start < seconds and outcome == 0:
        for c in cmds.take(N=100):
            if isinstance(c, TwistStamped):
                latest, latest_at, n_cmds = c, time.time(), n_cmds + 1
        if CLOCK_OFFSET[0] == 0.0 and time.time() - start >= jump_after:
            CLOCK_OFFSET[0] = jump_by
        for m in missions.take(N=100):
            if isinstance(m, MissionState):
                judged, outcome = judged + 1, max(outcome, int(m.outcome))
                if jump_by != 0.0 and CLOCK_OFFSET[0] == jump_by and abs(m.header.stamp.sec - time.time()) > abs(jump_by) / 2:
                    judged_after_jump += 1
        if latest is not None and time.time() - latest_at <= 0.25:
            tw = latest.twist
            if latest.header.frame_id == "map":
                x, y = x + tw.linear.x * dt, y + tw.linear.y * dt
            else:
                x, y = x + tw.linear.x * math.cos(yaw) * dt, y + tw.linear.x * math.sin(yaw) * dt
            yaw = math.atan2(math.sin(yaw + tw.angular.z * dt), math.cos(yaw + tw.angular.z * dt))
            speed = math.hypot(tw.linear.x, tw.linear.y)
        else:
            speed = 0.0
        battery -= 0.0005
        scan_w.write(LaserScan(Header(now(), "laser"), -FOV / 2, FOV / 2, FOV / (RAYS - 1), 0.0, dt, 0.05, 8.0, ranges, []))
        ox, oy, oyaw = in_odom(x, y, yaw)
        odom_w.write(Odometry(Header(now(), "odom"), "base_link", PoseWithCovariance(Pose(Point(ox, oy, 0.0), quat(oyaw)), [0.0] * 36),
                              TwistWithCovariance(Twist(Vector3(speed, 0.0, 0.0), Vector3(0.0, 0.0, 0.0)), [0.0] * 36)))
        battery_w.write(BatteryState(Header(now(), "base_link"), math.nan, math.nan, math.nan, math.nan, math.nan, math.nan, battery, 2, 0, 0, True, [], [], "", ""))
        steps += 1
        tick += dt
        time.sleep(max(0.0, tick - time.time()))
    print(json.dumps({"outcome": outcome, "x": x, "y": y, "cmds": n_cmds, "steps": steps, "judged": judged, "judged_after_jump": judged_after_jump}))


if __name__ == "__main__":
    main()
