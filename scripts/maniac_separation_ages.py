#!/usr/bin/env python3
"""For MANIAC's take down and uncover demonstrations, the moments where a hand-held object X
stops touching another object Y, with how long each had been in view by then: the `seen_for`
of the project's own keyframe graphs (keyframes since the object's segment first appeared;
S: in view since the demonstration's first keyframe).

Why: take down (lift X off Y) and uncover (lift the cover X off Y) share every contact; what
can tell them apart is whether Y stood there all along or came into view as X was lifted. No
model is involved; by default only the training and validation splits are read.

Usage:
    manigraph dataset export --dataset maniac --root ../shared/datasets/maniac --window 1 --out DIR
    python3 scripts/maniac_separation_ages.py DIR [SPLIT ...]   (default: training validation)
"""
import collections
import json
import os
import sys

ACTIONS = ("take down", "uncover")
SINCE_START = 2**32 - 1  # manigraph_core::graph::SEEN_SINCE_START


def demonstrations(root, splits):
    """{(split, demonstration): (label, [(nodes by id, touching id pairs)] in keyframe order)}."""
    with open(os.path.join(root, "index.json")) as file:
        index = json.load(file)
    demos = collections.OrderedDict()
    for entry in index["graphs"]:
        split = entry["file"].split("/")[0]
        if split not in splits or entry["label"] not in ACTIONS:
            continue
        with open(os.path.join(root, entry["file"])) as file:
            graph = json.load(file)
        nodes = {node["id"]: node for node in graph["nodes"]}
        touching = {frozenset((e["source"], e["target"])) for e in graph["edges"] if "touching" in e["relations"]}
        demos.setdefault((split, entry["sequence"]), (entry["label"], []))[1].append((nodes, touching))
    return demos


def separations(keyframes):
    """(X, Y, keyframe, seen_for of X, of Y) where a hand-held X stops touching Y."""
    age = lambda node: "S" if node["seen_for"] == SINCE_START else str(node["seen_for"])
    found = []
    for t in range(1, len(keyframes)):
        (_, before), (nodes, after) = keyframes[t - 1], keyframes[t]
        hands = {i for i, node in nodes.items() if node["class"] == "Hand"}
        for pair in before - after:
            a, b = tuple(pair)
            if a in hands or b in hands or a not in nodes or b not in nodes:
                continue
            held = [n for n in (a, b) if any(frozenset((n, h)) in before | after for h in hands)]
            if len(held) != 1:
                continue
            x, y = nodes[held[0]], nodes[b if held[0] == a else a]
            found.append((x["class"], y["class"], t, age(x), age(y)))
    return found


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    root, splits = sys.argv[1], sys.argv[2:] or ["training", "validation"]
    counts = collections.defaultdict(lambda: [0, 0])
    for (split, name), (label, keyframes) in demonstrations(root, splits).items():
        events = separations(keyframes)
        text = "; ".join(f"{x} off {y} at {t}: X {ax}, Y {ay}" for x, y, t, ax, ay in events)
        print(f"{split}/{name}: {text or 'no separation of a held object'}")
        counts[label][0] += sum(e[4] == "S" for e in events)
        counts[label][1] += sum(e[4] != "S" for e in events)
    for label in ACTIONS:
        since_start, later = counts[label]
        print(f"{label}: Y in view since the start in {since_start} separations, come into view later in {later}")


if __name__ == "__main__":
    main()
