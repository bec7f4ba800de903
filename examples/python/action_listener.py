#!/usr/bin/env python3
"""Print every manigraph action prediction published on /action_prediction.

A plain rclpy subscriber: needs rclpy and the manigraph_msgs interfaces (README, "Python
users"). Its QoS matches the publisher's (reliable, transient local, keep last 10), so it
also receives the latest predictions made before it started.

    python3 examples/python/action_listener.py            # until Ctrl-C
    python3 examples/python/action_listener.py --count 5 --json
"""

import argparse
import json
import sys
import time

import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from manigraph_msgs.msg import ActionPrediction


def as_dict(msg: ActionPrediction) -> dict:
    return {
        "stamp": [msg.header.stamp.sec, msg.header.stamp.nanosec],
        "frame_id": msg.header.frame_id,
        "action": msg.action,
        "confidence": msg.confidence,
        "labels": list(msg.labels),
        "probabilities": [float(p) for p in msg.probabilities],
        "window_size": msg.window_size,
        "window_stamps": [[t.sec, t.nanosec] for t in msg.window_stamps],
        "model_id": msg.model_id,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=0, help="exit after N messages (0: never)")
    parser.add_argument("--timeout", type=float, default=0.0, help="give up after S seconds (0: never)")
    parser.add_argument("--json", action="store_true", help="print each message as one JSON line")
    args = parser.parse_args()

    rclpy.init()
    node = rclpy.create_node("action_listener")
    qos = QoSProfile(
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
        history=HistoryPolicy.KEEP_LAST,
        depth=10,
    )
    received = 0

    def on_prediction(msg: ActionPrediction) -> None:
        nonlocal received
        received += 1
        if args.json:
            print(json.dumps(as_dict(msg)), flush=True)
        else:
            print(f"{msg.header.stamp.sec}.{msg.header.stamp.nanosec:09d} {msg.action} "
                  f"({msg.confidence:.2f}, window {msg.window_size}, {msg.model_id})", flush=True)

    node.create_subscription(ActionPrediction, "/action_prediction", on_prediction, qos)
    deadline = time.monotonic() + args.timeout if args.timeout > 0 else None
    try:
        while rclpy.ok() and (args.count == 0 or received < args.count):
            if deadline is not None and time.monotonic() > deadline:
                break
            rclpy.spin_once(node, timeout_sec=0.05)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    if args.count and received < args.count:
        print(f"received {received} of {args.count} predictions", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
