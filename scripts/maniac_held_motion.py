#!/usr/bin/env python3
"""Which way the hand-held objects of MANIAC's confused actions move in the image: per
demonstration, the held objects' displacements between consecutive keyframes (an object held
in both, not a hand, arm or body) summed and divided by the sum of their lengths, so the
direction is free of the unit (MANIAC's positions are pixels in some demonstrations and camera
metres in others; both have x to the right and y down). Per action: how many demonstrations
move up on the whole (y < 0), how many mostly sideways (|x| > |y|), and the mean of each
component.

Why: the five actions that share contacts in pairs (hiding / put on top / pushing, take down /
uncover) might differ in how the held object moves, a cue the graphs' relations leave out.
No model is involved; by default only the training and validation splits are read.

Then the same direction per window of 4 keyframes (the W = 4 model's demo-bounded windows),
and for each confused pair how many windows it reads right, leaving one demonstration out: a
window goes to the action whose mean window direction over the other demonstrations is
nearer, or, without a held object moving, to the action with more of those windows. Beside
it, the share of the pair's larger action, which reading every window as that action gets.

Usage:
    manigraph dataset export --dataset maniac --root ../shared/datasets/maniac --window 1 --out DIR
    python3 scripts/maniac_held_motion.py DIR [SPLIT ...]   (default: training validation)
"""
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from maniac_separation_ages import BODY, CONFUSED, demonstrations  # noqa: E402


def net_direction(keyframes):
    """(x, y) of the held objects' summed displacement over its summed length, and the number
    of displacements; None where no object is held in two consecutive keyframes."""
    total_x = total_y = length = 0.0
    count, before = 0, None
    for nodes, touching in keyframes:
        body = {i for i, node in nodes.items() if node["class"] in BODY}
        hands = {i for i, node in nodes.items() if node["class"] == "Hand"}
        held = {i for pair in touching if pair & hands for i in pair if i not in body}
        if before is not None:
            for i in held & before[1]:
                if i not in before[0] or before[0][i].get("position") is None or nodes[i].get("position") is None:
                    continue
                dx = nodes[i]["position"][0] - before[0][i]["position"][0]
                dy = nodes[i]["position"][1] - before[0][i]["position"][1]
                total_x, total_y, length = total_x + dx, total_y + dy, length + math.hypot(dx, dy)
                count += 1
        before = (nodes, held)
    if count == 0 or length == 0.0:
        return None
    return total_x / length, total_y / length, count


WINDOW = 4  # keyframes, the W = 4 goal's windows
PAIRS = (("take down", "uncover"), ("pushing", "hiding"), ("put on top", "take down"), ("put on top", "uncover"))


def window_directions(demos):
    """[(demonstration, action, (x, y) or None)] for every window of WINDOW keyframes."""
    windows = []
    for (_, name), (label, keyframes) in demos.items():
        for start in range(len(keyframes) - WINDOW + 1):
            found = net_direction(keyframes[start:start + WINDOW])
            windows.append((name, label, None if found is None else found[:2]))
    return windows


def read_leaving_one_out(windows, pair):
    """(windows of the pair, those with a held object moving, those read right, those of the
    moving ones read right, the larger action's windows), each window read by the nearer mean
    direction, one demonstration left out at a time."""
    ours = [w for w in windows if w[1] in pair]
    moving = sum(1 for w in ours if w[2] is not None)
    larger_count = max(sum(1 for w in ours if w[1] == action) for action in pair)
    right = right_moving = 0
    for left_out in sorted({name for name, _, _ in ours}):
        rest = [w for w in ours if w[0] != left_out]
        means = {}
        for action in pair:
            found = [d for _, label, d in rest if label == action and d is not None]
            if found:
                means[action] = (sum(x for x, _ in found) / len(found), sum(y for _, y in found) / len(found))
        larger = max(pair, key=lambda action: sum(1 for w in rest if w[1] == action))
        for name, label, direction in ours:
            if name != left_out:
                continue
            # Without a mean for both actions (a split too small) there is no nearer one.
            if direction is None or len(means) < len(pair):
                guess = larger
            else:
                guess = min(pair, key=lambda a: math.dist(direction, means[a]))
                right_moving += guess == label
            right += guess == label
    return len(ours), moving, right, right_moving, larger_count


def main():
    args = sys.argv[1:]
    if not args:
        raise SystemExit(__doc__)
    root, splits = args[0], args[1:] or ["training", "validation"]
    demos = demonstrations(root, splits, CONFUSED)
    rows = {}
    for (_, _), (label, keyframes) in demos.items():
        rows.setdefault(label, []).append(net_direction(keyframes))
    print(f"| action ({', '.join(splits)}) | demonstrations | with a held object moving | "
          "moving up on the whole | mostly sideways | mean x | mean y |")
    print("|---|---|---|---|---|---|---|")
    for label in CONFUSED:
        found = [r for r in rows.get(label, []) if r is not None]
        if not found:
            continue
        up = sum(1 for x, y, _ in found if y < 0)
        sideways = sum(1 for x, y, _ in found if abs(x) > abs(y))
        mean_x = sum(x for x, _, _ in found) / len(found)
        mean_y = sum(y for _, y, _ in found) / len(found)
        print(f"| {label} | {len(rows[label])} | {len(found)} | {up} | {sideways} | {mean_x:+.2f} | {mean_y:+.2f} |")
    windows = window_directions(demos)
    print()
    print(f"| pair (windows of {WINDOW} keyframes) | windows | with a held object moving | "
          "read right, one demonstration left out | of those moving | the larger action's share |")
    print("|---|---|---|---|---|---|")
    for pair in PAIRS:
        total, moving, right, right_moving, larger = read_leaving_one_out(windows, pair)
        if total == 0:
            continue
        of_moving = f"{right_moving / moving:.3f}" if moving else "-"
        print(f"| {' / '.join(pair)} | {total} | {moving} | {right / total:.3f} | "
              f"{of_moving} | {larger / total:.3f} |")


if __name__ == "__main__":
    main()
