"""Reads a rosbag2 bag with the `rosbags` library (independent of sarcoach) and prints, as JSON,
per topic: its type, message count, the number of distinct header stamps, the steps seen more
than once (a step the simulator republished because no command had come yet, as sec.nanosec),
the steps whose copies differ in any byte (a republished step must be the same message), the
first and last stamp and the smallest and largest gap between consecutive distinct stamps (ns),
and a few decoded fields of the last message. Markers (visualization_msgs/MarkerArray, which has
no header) are decoded with rosbags' own ROS 2 Jazzy definition, not the schema the bag carries
(so a layout that differs from Jazzy's fails here), and stamped by their first marker.

usage: read_bag.py BAG_DIR [--odom]   (--odom: also every odometry sample as [log_time_ns, x, y, speed])
"""
import json
import sys
from pathlib import Path

from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore


def main():
    out = {}
    odom = []
    stamps = {}
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([Path(sys.argv[1])], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        for conn, log_time, raw in reader.messages():
            if conn.msgtype == "visualization_msgs/msg/MarkerArray":
                msg = jazzy.deserialize_cdr(raw, conn.msgtype)
            else:
                msg = reader.deserialize(raw, conn.msgtype)
            if conn.msgtype == "nav_msgs/msg/Odometry":
                p = msg.pose.pose.position
                odom.append([log_time, p.x, p.y, msg.twist.twist.linear.x])
            t = out.setdefault(conn.topic, {"type": conn.msgtype, "count": 0})
            t["count"] += 1
            header = msg.markers[0].header if conn.msgtype == "visualization_msgs/msg/MarkerArray" else getattr(msg, "header", None)
            if header is not None:
                k = (header.stamp.sec, header.stamp.nanosec)
                seen = stamps.setdefault(conn.topic, {})
                first, n = seen.get(k, (bytes(raw), 0))
                seen[k] = (first, n + 1)
                if bytes(raw) != first:
                    t.setdefault("differing", []).append(f"{k[0]}.{k[1]:09d}")
            if conn.msgtype == "sarcoach_msgs/msg/Advice":
                t["last"] = {"regime": int(msg.regime), "w_sum": msg.w_avoid + msg.w_rec + msg.w_exp, "recommended": len(msg.recommended)}
            elif conn.msgtype == "sarcoach_msgs/msg/MissionState":
                t["last"] = {"outcome": int(msg.outcome), "step": int(msg.step), "return": msg.episode_return}
            elif conn.msgtype == "visualization_msgs/msg/MarkerArray":
                t["last"] = {"first_action": int(msg.markers[0].action), "frames": sorted({m.header.frame_id for m in msg.markers})}
                t["ns_seen"] = sorted(set(t.get("ns_seen", [])) | {m.ns for m in msg.markers[1:]})
            elif conn.msgtype == "sensor_msgs/msg/LaserScan":
                t["last"] = {"rays": len(msg.ranges)}
            elif conn.msgtype == "nav_msgs/msg/OccupancyGrid":
                t["last"] = {"cells": len(msg.data), "width": int(msg.info.width)}
    for topic, seen in stamps.items():
        out[topic]["stamps"] = len(seen)
        out[topic]["repeated"] = [f"{s}.{n:09d}" for (s, n), (_, c) in sorted(seen.items()) if c > 1]
        out[topic].setdefault("differing", [])
        ns = sorted(sec * 1_000_000_000 + nsec for sec, nsec in seen)
        out[topic]["span_ns"] = [ns[0], ns[-1]]
        gaps = [b - a for a, b in zip(ns, ns[1:])]
        out[topic]["gap_ns"] = [min(gaps), max(gaps)] if gaps else None
    if "--odom" in sys.argv:
        out["odom_samples"] = odom
    print(json.dumps(out))


if __name__ == "__main__":
    main()
