#!/usr/bin/env python3
"""What the hand holds in each MANIAC test demonstration, and how often training and validation
demonstrations of the same action hold that class.

An object is held in a keyframe when it touches a Hand node (Hand, Arm and Body themselves are
not counted). A demonstration's held class is the class held in the most keyframes. For each
test demonstration this prints its held class, how many training + validation demonstrations
of its action hold that class (in any keyframe) and which other action holds it most often;
with --predictions, the share of its windows each report got right.

Why: take down (lift X off Y) and uncover (lift a cover X off Y) share their contacts, and a
model that learnt "a cup is taken down, a bowl is lifted off" has nothing to go on when the
test demonstration holds a class its action was never done with. No model is involved unless
--predictions is given; the graphs are the project's own (`manigraph dataset export`).

Usage:
    manigraph dataset export --dataset maniac --root ../shared/datasets/maniac --window 1 --out DIR
    python3 scripts/maniac_held_classes.py DIR [--predictions REPORT.json ...]
    (REPORT: `manigraph evaluate ... --split test --with-predictions --json REPORT.json`)
"""
import argparse
import collections
import json
import os

NOT_HELD = {"Hand", "Arm", "Body"}


def held_per_keyframe(root):
    """{(split, demonstration): (action, [set of held classes per keyframe])}"""
    with open(os.path.join(root, "index.json")) as file:
        index = json.load(file)
    if index["window"] != 1:
        raise SystemExit(f"{root}: export with --window 1 (got {index['window']})")
    demos = {}
    for entry in index["graphs"]:
        with open(os.path.join(root, entry["file"])) as file:
            graph = json.load(file)
        classes = {node["id"]: node["class"] for node in graph["nodes"]}
        held = set()
        for edge in graph["edges"]:
            if "touching" not in edge["relations"]:
                continue
            pair = (classes[edge["source"]], classes[edge["target"]])
            for this, other in (pair, pair[::-1]):
                if this == "Hand" and other not in NOT_HELD:
                    held.add(other)
        key = (entry["file"].split("/")[0], entry["sequence"])
        demos.setdefault(key, (entry["label"], []))[1].append(held)
    return demos


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("export", help="`manigraph dataset export --window 1` folder")
    parser.add_argument("--predictions", nargs="*", default=[],
                        help="test reports written with --with-predictions")
    args = parser.parse_args()
    demos = held_per_keyframe(args.export)

    # Training + validation: which demonstrations of each action hold each class.
    holders = collections.defaultdict(collections.Counter)  # class -> action -> demos
    per_action = collections.Counter()
    for (split, _), (action, steps) in demos.items():
        if split == "test":
            continue
        per_action[action] += 1
        for cls in set().union(*steps):
            holders[cls][action] += 1

    reports = []
    for path in args.predictions:
        with open(path) as file:
            report = json.load(file)
        if "predictions" not in report:
            raise SystemExit(f"{path}: no window predictions (evaluate with --with-predictions)")
        right = collections.defaultdict(lambda: [0, 0])
        for window in report["predictions"]:
            right[window["demonstration"]][0] += window["label"] == window["predicted"]
            right[window["demonstration"]][1] += 1
        reports.append((os.path.basename(path), right))

    header = "| test demonstration | action | held class (keyframes) | training + validation demonstrations of the action holding it | other action holding it most |"
    print(header + "".join(f" {name} windows right |" for name, _ in reports))
    print("|---" * (5 + len(reports)) + "|")
    for (split, demo), (action, steps) in sorted(demos.items(), key=lambda kv: (kv[1][0], kv[0][1])):
        if split != "test":
            continue
        counts = collections.Counter(cls for held in steps for cls in held)
        if counts:
            cls, keyframes = counts.most_common(1)[0]
            same = holders[cls][action]
            others = [(n, a) for a, n in holders[cls].items() if a != action]
            other = max(others) if others else None
            held_text = f"{cls} ({keyframes})"
            same_text = f"{same} of {per_action[action]}"
            other_text = f"{other[1]}, {other[0]} of {per_action[other[1]]}" if other else "none"
        else:
            held_text, same_text, other_text = "nothing", "-", "-"
        row = f"| {demo} | {action} | {held_text} | {same_text} | {other_text} |"
        for _, right in reports:
            hits, total = right.get(demo, (0, 0))
            row += f" {hits} of {total} |" if total else " - |"
        print(row)


if __name__ == "__main__":
    main()
