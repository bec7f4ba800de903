#!/usr/bin/env python3
"""For MANIAC's take down and uncover demonstrations, the moments where a hand-held object X
stops touching another object Y, with how long each had been in view by then (keyframes since
its segment first appeared; S: in view since the demonstration's first keyframe).

Why: take down (lift X off Y) and uncover (lift the cover X off Y) share every contact; what
can tell them apart is whether Y stood there all along or came into view as X was lifted. This
reads the GraphML files only (no model), by default the training and validation splits.

    usage: scripts/maniac_separation_ages.py [SPLIT ...]   (default: training validation)
"""

import os
import re
import sys
from pathlib import Path

SHARED = Path(os.environ.get("MANIGRAPH_SHARED", Path(__file__).resolve().parents[2] / "shared"))
ACTIONS = ("TAKE_DOWN", "UNCOVER")


def keyframes(path):
    """[(nodes, touching pairs)] per keyframe, `null` segments left out, and id -> name."""
    text = path.read_text()
    names = dict(re.findall(r'<Object id="(\d+)" obj="(\w+)"', text))
    frames = []
    for body in re.findall(r"<KeyFrame ID=\"\d+\">(.*?)</KeyFrame>", text, re.S):
        nodes = {n for n in re.findall(r"<Node [^>]*\bid=\"(\d+)\"", body) if names.get(n, "null") != "null"}
        touching = set()
        for tag in re.findall(r"<Edge [^>]*>", body):
            attr = dict(re.findall(r'(\w+)="([^"]*)"', tag))
            if attr.get("relation") == "Touching" and attr["source"] in nodes and attr["target"] in nodes:
                touching.add(frozenset((attr["source"], attr["target"])))
        frames.append((nodes, touching))
    return frames, names


def separations(frames, names):
    """(X, Y, keyframe, age of X, age of Y) where hand-held X stops touching Y."""
    first = {}
    for t, (nodes, _) in enumerate(frames):
        for n in nodes:
            first.setdefault(n, t)
    hands = {i for i, name in names.items() if name == "Hand"}
    age = lambda n, t: "S" if first[n] == 0 else str(t - first[n])
    found = []
    for t in range(1, len(frames)):
        (_, before), (nodes, after) = frames[t - 1], frames[t]
        for pair in before - after:
            a, b = tuple(pair)
            if a in hands or b in hands or a not in nodes or b not in nodes:
                continue
            held = [n for n in (a, b) if any(frozenset((n, h)) in before | after for h in hands)]
            if len(held) != 1:
                continue
            x = held[0]
            y = b if x == a else a
            found.append((names[x], names[y], t, age(x, t), age(y, t)))
    return found


def main():
    splits = sys.argv[1:] or ["training", "validation"]
    root = SHARED / "datasets" / "maniac"
    for action in ACTIONS:
        since_start = young = 0
        for split in splits:
            for demo in sorted((root / split / f"{action}_SECs").iterdir()):
                events = separations(*keyframes(demo / "GraphML.xml"))
                text = "; ".join(f"{x} off {y} at {t}: X {ax}, Y {ay}" for x, y, t, ax, ay in events)
                print(f"{split}/{demo.name}: {text or 'no separation of a held object'}")
                since_start += sum(e[4] == "S" for e in events)
                young += sum(e[4] != "S" for e in events)
        print(f"{action}: Y in view since the start in {since_start} separations, come into view later in {young}\n")


if __name__ == "__main__":
    main()
