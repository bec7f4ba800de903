#!/usr/bin/env python3
"""For MANIAC's take down and uncover demonstrations, the moments where a hand-held object X
stops touching another object Y, with how long each had been in view by then: the `seen_for`
of the project's own keyframe graphs (keyframes since the object's segment first appeared;
S: in view since the demonstration's first keyframe).

Why: take down (lift X off Y) and uncover (lift the cover X off Y) share every contact; what
can tell them apart is whether Y stood there all along or came into view as X was lifted. No
model is involved; by default only the training and validation splits are read.

With --near-held: for the actions that take down and uncover are confused with, the
keyframes of each demonstration where an object (not a hand, arm or body) that came into view in
the last 3 keyframes is held by a hand or touches a held object (what
`manigraph_core::features::near_held_instances` keeps of the time in view), where it touches a
held object without being held (`beside_held_instances`), and where it is anywhere in the graph;
then the keyframes where an object missing from the keyframe before appears touching a held
object, not held itself (`appears_beside_held`, which reads one window only), and where one
appears anywhere; last, the mirror of that: the keyframes where an object touching a held one,
not held itself, is missing from the next keyframe (it vanishes beside the held object, as a
hidden object does under its cover), and where one vanishes anywhere.

With --synthetic FILE (instead of DIR): the same for scripted demonstrations saved by
`manigraph evaluate-demos --save-sequences FILE`, their time in view counted here as the
project's `SeenForTracker` counts it (keyframes since an instance's first graph).

Usage:
    manigraph dataset export --dataset maniac --root ../shared/datasets/maniac --window 1 --out DIR
    python3 scripts/maniac_separation_ages.py [--near-held] DIR [SPLIT ...]   (default: training validation)
    python3 scripts/maniac_separation_ages.py --near-held --synthetic FILE
"""
import collections
import json
import os
import sys

ACTIONS = ("take down", "uncover")
CONFUSED = ("hiding", "pushing", "put on top", "take down", "uncover")
BODY = ("Hand", "Arm", "Body")
RECENT = 3  # keyframes: "came into view" means seen_for of at most this
SINCE_START = 2**32 - 1  # manigraph_core::graph::SEEN_SINCE_START


def demonstrations(root, splits, actions=ACTIONS):
    """{(split, demonstration): (label, [(nodes by id, touching id pairs)] in keyframe order)}
    of the given splits and actions (None: every action)."""
    with open(os.path.join(root, "index.json")) as file:
        index = json.load(file)
    # One graph per keyframe: a larger window would repeat keyframes across graphs.
    if index["window"] != 1:
        raise SystemExit(f"{root}: export with --window 1 (got {index['window']})")
    demos = collections.OrderedDict()
    for entry in index["graphs"]:
        split = entry["file"].split("/")[0]
        if split not in splits or (actions is not None and entry["label"] not in actions):
            continue
        with open(os.path.join(root, entry["file"])) as file:
            graph = json.load(file)
        nodes = {node["id"]: node for node in graph["nodes"]}
        touching = {frozenset((e["source"], e["target"])) for e in graph["edges"] if "touching" in e["relations"]}
        demos.setdefault((split, entry["sequence"]), (entry["label"], []))[1].append((nodes, touching))
    return demos


def synthetic_demonstrations(path, actions=CONFUSED):
    """demonstrations() of a labelled-sequences file (None: every action), with seen_for
    counted from each instance's first graph."""
    with open(path) as file:
        saved = json.load(file)
    classes, relations = saved["object_classes"], saved["relations"]
    touching_bit = 1 << relations.index("touching")
    demos = collections.OrderedDict()
    for sequence in saved["sequences"]:
        if actions is not None and sequence["action"] not in actions:
            continue
        first_graph, keyframes = {}, []
        for t, graph in enumerate(sequence["graphs"]):
            nodes = {}
            for o in graph["objects"]:
                first = first_graph.setdefault(o["instance"], t)
                seen_for = SINCE_START if first == 0 else t - first
                nodes[o["instance"]] = {"class": classes[o["class"]], "seen_for": seen_for}
            names = [o["instance"] for o in graph["objects"]]
            touching = {
                frozenset((names[r["source"]], names[r["target"]]))
                for r in graph["relations"]
                if r["types"] & touching_bit
            }
            keyframes.append((nodes, touching))
        demos[("synthetic", sequence["id"])] = (sequence["action"], keyframes)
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


def recent_objects(keyframes):
    """Per keyframe: new objects (held or touching a held one, touching a held one and not
    held, anywhere), then objects missing from the keyframe before (touching a held one and
    not held, anywhere), then objects missing from the keyframe after (the same two)."""
    marks, before = [], None
    for t, (nodes, touching) in enumerate(keyframes):
        body = {i for i, node in nodes.items() if node["class"] in BODY}
        hands = {i for i, node in nodes.items() if node["class"] == "Hand"}
        held = {i for pair in touching if pair & hands for i in pair if i not in body}
        beside = {i for pair in touching if pair & held for i in pair if i not in body | held}
        recent = {i for i, node in nodes.items() if i not in body and node["seen_for"] <= RECENT}
        appeared = set() if before is None else {i for i in nodes if i not in before | body}
        after = keyframes[t + 1][0] if t + 1 < len(keyframes) else nodes
        vanishing = {i for i in nodes if i not in after and i not in body}
        before = set(nodes)
        marks.append(
            (
                len(recent & (held | beside)),
                len(recent & beside),
                len(recent),
                len(appeared & beside),
                len(appeared),
                len(vanishing & beside),
                len(vanishing),
            )
        )
    return marks


def near_held(demos):
    counts = [collections.Counter() for _ in range(7)]
    for (split, name), (label, keyframes) in demos.items():
        marks = recent_objects(keyframes)
        row = lambda k: "".join(str(m[k]) if m[k] else "." for m in marks)
        print(
            f"{split}/{name}: new near held {row(0)}  beside held {row(1)}  anywhere {row(2)};"
            f" appears beside held {row(3)}  anywhere {row(4)};"
            f" vanishes beside held {row(5)}  anywhere {row(6)}"
        )
        for k, count in enumerate(counts):
            count[label] += any(m[k] for m in marks)
    for label in CONFUSED:
        total = sum(demo_label == label for demo_label, _ in demos.values())
        near, beside, anywhere, appears_beside, appears, vanishes_beside, vanishes = (
            count[label] for count in counts
        )
        print(
            f"{label} ({total} demonstrations): a new object near a held one in {near},"
            f" beside one in {beside}, anywhere in {anywhere}; an object appears beside a held"
            f" one in {appears_beside}, anywhere in {appears}; an object vanishes beside a held"
            f" one in {vanishes_beside}, anywhere in {vanishes}"
        )


def main():
    args = sys.argv[1:]
    near, synthetic = "--near-held" in args, "--synthetic" in args
    args = [a for a in args if a not in ("--near-held", "--synthetic")]
    if not args or (synthetic and not near):
        sys.exit(__doc__)
    root, splits = args[0], args[1:] or ["training", "validation"]
    if near:
        near_held(synthetic_demonstrations(root) if synthetic else demonstrations(root, splits, CONFUSED))
        return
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
