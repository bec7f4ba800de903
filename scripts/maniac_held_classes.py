#!/usr/bin/env python3
"""What the hand holds in each MANIAC test demonstration, and how often training and validation
demonstrations of the same action hold that class.

An object is held in a keyframe when it touches a Hand node (Hand, Arm and Body themselves are
not counted). A demonstration's held class is the class held in the most keyframes. For each
test demonstration this prints its held class, how many training + validation demonstrations
of its action hold that class (in any keyframe) and which other action holds it most often;
with --predictions, the share of its windows each report got right, and those windows grouped
by that count.

With --synthetic FILE (instead of the export): the held class of each scripted demonstration
saved by `manigraph evaluate-demos --save-sequences FILE`, counted per action (how varied what
the scripts hold is).

With --held-out (instead): the same grouping for cross-validation held-out reports
(`scripts/cross_validate.sh` writes them with every window's prediction), each held-out
demonstration's count taken over the training + validation demonstrations outside its fold
(the ones its model was trained with; the synthetic scenes are not counted).

Why: take down (lift X off Y) and uncover (lift a cover X off Y) share their contacts, and a
model that learnt "a cup is taken down, a bowl is lifted off" has nothing to go on when the
test demonstration holds a class its action was never done with. No model is involved unless
--predictions is given; the graphs are the project's own (`manigraph dataset export`).

Usage:
    manigraph dataset export --dataset maniac --root ../shared/datasets/maniac --window 1 --out DIR
    python3 scripts/maniac_held_classes.py DIR [--predictions REPORT.json ...]
    (REPORT: `manigraph evaluate ... --split test --with-predictions --json REPORT.json`)
    python3 scripts/maniac_held_classes.py DIR --held-out FOLD_REPORT.json [...]
    python3 scripts/maniac_held_classes.py --synthetic SEQUENCES.json
    (--actions "hiding,pushing,put on top,take down,uncover": group only those actions' windows)
"""
import argparse
import collections
import json
import os

from maniac_separation_ages import BODY, demonstrations, synthetic_demonstrations  # the same readers

SPLITS = ("training", "validation", "test")


def held_classes(keyframes):
    """The set of classes a hand touches (Hand, Arm and Body left out), per keyframe."""
    steps = []
    for nodes, touching in keyframes:
        hands = {i for i, node in nodes.items() if node["class"] == "Hand"}
        steps.append({nodes[i]["class"] for pair in touching if pair & hands for i in pair
                      if nodes[i]["class"] not in BODY})
    return steps


def held_per_keyframe(root):
    """{demonstration: (split, action, [set of held classes per keyframe])}"""
    demos = {}
    for (split, name), (action, keyframes) in demonstrations(root, SPLITS, actions=None).items():
        demos[name] = (split, action, held_classes(keyframes))
    return demos


def print_synthetic(path):
    """Per action of a labelled-sequences file: its demonstrations' held classes, counted."""
    per_action = collections.defaultdict(collections.Counter)
    for action, keyframes in synthetic_demonstrations(path, actions=None).values():
        held = held_class(held_classes(keyframes))
        per_action[action][held[0] if held else "nothing"] += 1
    print("| action | demonstrations | held classes | held class (demonstrations) |")
    print("|---|---|---|---|")
    for action in sorted(per_action):
        counts = per_action[action]
        listed = ", ".join(f"{cls} ({n})" for cls, n in sorted(counts.items(), key=lambda c: (-c[1], c[0])))
        print(f"| {action} | {sum(counts.values())} | {len(counts)} | {listed} |")


def held_class(steps):
    """(class, keyframes) held in the most keyframes, or None."""
    counts = collections.Counter(cls for held in steps for cls in held)
    return counts.most_common(1)[0] if counts else None


def holding_count(holders, action, steps):
    """How many demonstrations of `action` in `holders` hold this demonstration's held class."""
    held = held_class(steps)
    return holders[held[0]][action] if held else 0


def holders_of(demos, names):
    """class -> action -> how many of the demonstrations `names` hold it; and demos per action."""
    holders = collections.defaultdict(collections.Counter)
    per_action = collections.Counter()
    for name in names:
        _, action, steps = demos[name]
        per_action[action] += 1
        for cls in set().union(*steps):
            holders[cls][action] += 1
    return holders, per_action


def read_predictions(path):
    """demonstration -> [windows right, windows] of a report written with --with-predictions."""
    with open(path) as file:
        report = json.load(file)
    if "predictions" not in report:
        raise SystemExit(f"{path}: no window predictions (evaluate with --with-predictions)")
    right = collections.defaultdict(lambda: [0, 0])
    for window in report["predictions"]:
        right[window["demonstration"]][0] += window["label"] == window["predicted"]
        right[window["demonstration"]][1] += 1
    return right


GROUPS = ("none", "1 or 2", "3 or more")


def group_of(count):
    return GROUPS[0] if count == 0 else GROUPS[1] if count <= 2 else GROUPS[2]


def print_groups(title, rows):
    """rows: (count of training demonstrations of the action holding the class, right, windows)."""
    totals = {g: [0, 0, 0] for g in GROUPS}
    for count, right, windows in rows:
        total = totals[group_of(count)]
        total[0] += 1
        total[1] += right
        total[2] += windows
    print(f"\n| {title}: training demonstrations of the action holding the held class | demonstrations | windows | accuracy |")
    print("|---|---|---|---|")
    for group, (n, right, windows) in totals.items():
        accuracy = f"{right / windows:.3f}" if windows else "-"
        print(f"| {group} | {n} | {windows} | {accuracy} |")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("export", nargs="?", help="`manigraph dataset export --window 1` folder")
    parser.add_argument("--synthetic", default=None,
                        help="a labelled-sequences file (`evaluate-demos --save-sequences`) instead")
    parser.add_argument("--predictions", nargs="*", default=[],
                        help="test reports written with --with-predictions")
    parser.add_argument("--held-out", nargs="*", default=[],
                        help="cross-validation held-out reports (with window predictions)")
    parser.add_argument("--actions", default=None,
                        help="comma-separated actions the grouped tables keep (default: all)")
    args = parser.parse_args()
    if args.synthetic is not None:
        print_synthetic(args.synthetic)
        return
    if args.export is None:
        parser.error("give the export folder (or --synthetic FILE)")
    demos = held_per_keyframe(args.export)
    seen = [name for name, (split, _, _) in demos.items() if split != "test"]
    actions = {action for _, action, _ in demos.values()}
    kept = actions if args.actions is None else set(args.actions.split(","))
    if kept - actions:
        raise SystemExit(f"--actions: unknown {sorted(kept - actions)} (known: {sorted(actions)})")
    scope = "all actions" if args.actions is None else args.actions

    if args.held_out:
        rows = []
        for path in args.held_out:
            right = read_predictions(path)
            unknown = sorted(set(right) - set(seen))
            if unknown:
                raise SystemExit(f"{path}: not training or validation demonstrations: {unknown[:3]}")
            holders, _ = holders_of(demos, [n for n in seen if n not in right])
            for name, (hits, windows) in right.items():
                _, action, steps = demos[name]
                if action in kept:
                    rows.append((holding_count(holders, action, steps), hits, windows))
        print_groups(f"held out ({len(args.held_out)} reports, {scope})", rows)
        return

    # Training + validation: which demonstrations of each action hold each class.
    holders, per_action = holders_of(demos, seen)
    reports = [(os.path.basename(path), read_predictions(path)) for path in args.predictions]

    header = "| test demonstration | action | held class (keyframes) | training + validation demonstrations of the action holding it | other action holding it most |"
    print(header + "".join(f" {name} windows right |" for name, _ in reports))
    print("|---" * (5 + len(reports)) + "|")
    grouped = [[] for _ in reports]
    tests = [name for name, (split, _, _) in demos.items() if split == "test"]
    for name in sorted(tests, key=lambda n: (demos[n][1], n)):
        _, action, steps = demos[name]
        held = held_class(steps)
        same = holding_count(holders, action, steps)
        if held:
            cls, keyframes = held
            others = [(n, a) for a, n in holders[cls].items() if a != action]
            other = max(others) if others else None
            held_text = f"{cls} ({keyframes})"
            same_text = f"{same} of {per_action[action]}"
            other_text = f"{other[1]}, {other[0]} of {per_action[other[1]]}" if other else "none"
        else:
            held_text, same_text, other_text = "nothing", "-", "-"
        row = f"| {name} | {action} | {held_text} | {same_text} | {other_text} |"
        for k, (_, right) in enumerate(reports):
            hits, total = right.get(name, (0, 0))
            row += f" {hits} of {total} |" if total else " - |"
            if action in kept:
                grouped[k].append((same, hits, total))
        print(row)
    for (title, _), rows in zip(reports, grouped):
        print_groups(f"{title} ({scope})", rows)


if __name__ == "__main__":
    main()
