#!/usr/bin/env python3
"""rclpy publisher of manigraph_msgs/SceneGraph: publishes the messages of a JSON-lines file
(one message per line, field names as in the .msg) on /scene_graph, after a subscriber
matched, at --rate-hz. Used by tests/ros_graph.rs to drive our gnn_predictor from a real
ROS 2 peer."""

import argparse
import json
import sys
import time

import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, Quaternion, Vector3
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Header

from manigraph_msgs.msg import Relation, SceneGraph, SceneObject


def to_time(t: dict) -> Time:
    return Time(sec=t["sec"], nanosec=t["nanosec"])


def to_msg(d: dict) -> SceneGraph:
    objects = []
    for o in d["objects"]:
        p, q, s = o["pose"]["position"], o["pose"]["orientation"], o["box_size"]
        objects.append(SceneObject(
            class_name=o["class_name"], instance_id=o["instance_id"],
            pose=Pose(position=Point(**p), orientation=Quaternion(**q)),
            box_size=Vector3(**s), confidence=o["confidence"]))
    relations = [Relation(subject=r["subject"], object=r["object"], relation_type=r["relation_type"])
                 for r in d["relations"]]
    return SceneGraph(
        header=Header(stamp=to_time(d["header"]["stamp"]), frame_id=d["header"]["frame_id"]),
        objects=objects, relations=relations, keyframe=d["keyframe"],
        source_stamps=[to_time(t) for t in d["source_stamps"]], recording_id=d["recording_id"])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("messages", help="JSON-lines file of SceneGraph messages")
    parser.add_argument("--rate-hz", type=float, default=100.0)
    parser.add_argument("--wait-timeout", type=float, default=20.0)
    args = parser.parse_args()
    with open(args.messages) as f:
        messages = [to_msg(json.loads(line)) for line in f if line.strip()]

    rclpy.init()
    node = rclpy.create_node("scene_graph_publisher_py")
    # The registry's scene-graph QoS: reliable, transient local, keep last 100.
    qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     history=HistoryPolicy.KEEP_LAST, depth=100)
    publisher = node.create_publisher(SceneGraph, "/scene_graph", qos)
    deadline = time.monotonic() + args.wait_timeout
    while publisher.get_subscription_count() == 0:
        if time.monotonic() > deadline:
            print("no subscriber matched /scene_graph", file=sys.stderr)
            return 1
        rclpy.spin_once(node, timeout_sec=0.05)
    for msg in messages:
        publisher.publish(msg)
        time.sleep(1.0 / args.rate_hz)
    # Let reliable delivery finish before leaving.
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(f"published {len(messages)}", flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
