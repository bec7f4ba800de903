#!/usr/bin/env python3
"""The independent rosbag2 side of tests/ros_graph.rs, with the PyPI `rosbags` package.

  read BAG     decode every message of a bag with types built from our msgs/*.msg text
               (nothing from our Rust code), check the metadata and type hashes, print a
               JSON summary
  write BAG JSONL
               write a rosbag2 MCAP bag (version 9) of SceneGraph messages on /scene_graph
               from a JSON-lines file (one message per line, .msg field names)
"""

import json
import sys
from pathlib import Path

from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

REPO = Path(__file__).resolve().parents[2]


def typestore():
    store = get_typestore(Stores.ROS2_KILTED)
    types = {}
    for path in sorted((REPO / "msgs" / "msg").glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"manigraph_msgs/msg/{path.stem}"))
    store.register(types)
    return store


def read(bag: str) -> int:
    store = typestore()
    summary = {"topics": {}, "actions": [], "keyframes": 0}
    with Reader(bag) as reader:
        for conn in reader.connections:
            expected = store.hash_rihs01(conn.msgtype)
            if conn.digest != expected:
                print(f"{conn.topic}: type hash {conn.digest} != {expected}", file=sys.stderr)
                return 1
            summary["topics"][conn.topic] = {"type": conn.msgtype, "count": conn.msgcount,
                                             "decoded": 0}
        for conn, _timestamp, raw in reader.messages():
            msg = store.deserialize_cdr(raw, conn.msgtype)
            summary["topics"][conn.topic]["decoded"] += 1
            if conn.msgtype == "manigraph_msgs/msg/ActionPrediction":
                assert abs(sum(msg.probabilities) - 1.0) < 1e-3, msg.probabilities
                assert msg.action in msg.labels
                summary["actions"].append(msg.action)
            elif conn.msgtype == "manigraph_msgs/msg/SceneGraph":
                for r in msg.relations:
                    assert r.subject < len(msg.objects) and r.object < len(msg.objects)
                summary["keyframes"] += int(msg.keyframe)
    print(json.dumps(summary))
    return 0


def to_msg(store, d: dict):
    ns = store.types
    Time = ns["builtin_interfaces/msg/Time"]
    t = lambda x: Time(sec=x["sec"], nanosec=x["nanosec"])
    Pose, Point, Quat, Vec3 = (ns["geometry_msgs/msg/Pose"], ns["geometry_msgs/msg/Point"],
                               ns["geometry_msgs/msg/Quaternion"], ns["geometry_msgs/msg/Vector3"])
    objects = [ns["manigraph_msgs/msg/SceneObject"](
        class_name=o["class_name"], instance_id=o["instance_id"],
        pose=Pose(position=Point(**o["pose"]["position"]),
                  orientation=Quat(**o["pose"]["orientation"])),
        box_size=Vec3(**o["box_size"]), confidence=o["confidence"]) for o in d["objects"]]
    relations = [ns["manigraph_msgs/msg/Relation"](**r) for r in d["relations"]]
    header = ns["std_msgs/msg/Header"](stamp=t(d["header"]["stamp"]), frame_id=d["header"]["frame_id"])
    return ns["manigraph_msgs/msg/SceneGraph"](
        header=header, objects=objects, relations=relations, keyframe=d["keyframe"],
        source_stamps=[t(x) for x in d["source_stamps"]], recording_id=d["recording_id"])


def write(bag: str, jsonl: str) -> int:
    store = typestore()
    with open(jsonl) as f:
        messages = [json.loads(line) for line in f if line.strip()]
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/scene_graph", "manigraph_msgs/msg/SceneGraph", typestore=store)
        for d in messages:
            stamp = d["header"]["stamp"]
            ns = stamp["sec"] * 1_000_000_000 + stamp["nanosec"]
            writer.write(conn, ns, store.serialize_cdr(to_msg(store, d), conn.msgtype))
    print(json.dumps({"written": len(messages)}))
    return 0


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "read":
        sys.exit(read(sys.argv[2]))
    if len(sys.argv) == 4 and sys.argv[1] == "write":
        sys.exit(write(sys.argv[2], sys.argv[3]))
    print(__doc__, file=sys.stderr)
    sys.exit(2)
