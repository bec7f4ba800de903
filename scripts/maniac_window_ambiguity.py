"""How far the touching relations alone can tell MANIAC's actions apart.

Reads the windows of `manigraph dataset export --window W` (the project's own demo-bounded
windows, as the model sees them). Each window gets a signature: per step the set of
touching pairs, either with the object classes ("classes") or with every class but Hand
replaced by one anonymous object ("structure"). Any classifier that sees only that
signature must give all windows with the same signature one label, so the share of windows
whose signature's most common label is another label is a floor on its error (on the
windows themselves).

Usage, per window size W:
    manigraph dataset export --dataset maniac --root ../shared/datasets/maniac --window W --out DIR
    python3 scripts/maniac_window_ambiguity.py DIR [DIR ...]
"""
import collections
import json
import os
import sys


def anonymous(pairs):
    role = lambda name: "Hand" if name == "Hand" else "object"
    return tuple(sorted(tuple(sorted(map(role, pair))) for pair in pairs))


def load_windows(root):
    """(window size, {split: [(label, touching pairs per step)]}) of one export."""
    with open(os.path.join(root, "index.json")) as file:
        index = json.load(file)
    splits = collections.defaultdict(list)
    for entry in index["graphs"]:
        with open(os.path.join(root, entry["file"])) as file:
            graph = json.load(file)
        nodes = {node["id"]: node for node in graph["nodes"]}
        steps = [set() for _ in entry["frames"]]
        for edge in graph["edges"]:
            if "touching" in edge["relations"]:
                a, b = nodes[edge["source"]], nodes[edge["target"]]
                steps[a["step"]].add(tuple(sorted((a["class"], b["class"]))))
        split = entry["file"].split("/")[0]
        splits[split].append((entry["label"], [tuple(sorted(s)) for s in steps]))
    return index["window"], splits


def signatures(windows, kind):
    for label, steps in windows:
        yield label, tuple(anonymous(s) if kind == "structure" else s for s in steps)


def main():
    print("| W | signature | training+validation windows | of them with another label's signature (error floor) | test windows | test signatures seen in training+validation | of those, majority label right |")
    print("|---|---|---|---|---|---|---|")
    for root in sys.argv[1:]:
        window, splits = load_windows(root)
        for kind in ("classes", "structure"):
            seen = list(signatures(splits["training"] + splits["validation"], kind))
            labels = collections.defaultdict(collections.Counter)
            for label, signature in seen:
                labels[signature][label] += 1
            floor = sum(sum(c.values()) - max(c.values()) for c in labels.values())
            test = list(signatures(splits["test"], kind))
            known = [(label, labels[signature]) for label, signature in test if signature in labels]
            right = sum(1 for label, counts in known if counts.most_common(1)[0][0] == label)
            print(f"| {window} | {kind} | {len(seen)} | {floor} ({floor / len(seen):.1%}) | {len(test)} | "
                  f"{len(known)} | {right} |")


if __name__ == "__main__":
    main()
