"""How far the touching relations alone can tell MANIAC's actions apart.

For each demo-bounded window of W keyframes, a signature: per keyframe the set of touching
pairs, either with the object classes ("classes") or with every class but Hand replaced by
one anonymous object ("structure"). Any classifier that sees only that signature must give
all windows with the same signature one label, so the share of windows whose signature's
most common label is another label is a floor on its error (on the windows themselves).

Usage (after `manigraph dataset export --dataset maniac --root ../shared/datasets/maniac --out DIR`):
    python3 scripts/maniac_window_ambiguity.py DIR [W ...]
"""
import collections
import json
import os
import sys


def load_split(root, split):
    """{sequence: (label, [touching pairs per keyframe])}, keyframes in frame order."""
    sequences = {}
    for sequence in sorted(os.listdir(os.path.join(root, split))):
        folder = os.path.join(root, split, sequence)
        frames = sorted(os.listdir(folder), key=lambda name: int(name[len("frame_"):-len(".json")]))
        keyframes, label = [], None
        for frame in frames:
            with open(os.path.join(folder, frame)) as file:
                graph = json.load(file)
            label = graph["graph"]["label"]
            classes = {node["id"]: node["class"] for node in graph["nodes"]}
            pairs = {tuple(sorted((classes[e["source"]], classes[e["target"]])))
                     for e in graph["edges"] if "touching" in e["relations"]}
            keyframes.append(tuple(sorted(pairs)))
        sequences[sequence] = (label, keyframes)
    return sequences


def anonymous(pairs):
    role = lambda name: "Hand" if name == "Hand" else "object"
    return tuple(sorted(tuple(sorted(map(role, pair))) for pair in pairs))


def windows(sequences, window, kind):
    for label, keyframes in sequences.values():
        for start in range(max(1, len(keyframes) - window + 1)):
            steps = keyframes[start:start + window]
            yield label, tuple(anonymous(s) if kind == "structure" else s for s in steps)


def main():
    root = sys.argv[1]
    sizes = [int(w) for w in sys.argv[2:]] or [1, 2, 4]
    splits = {name: load_split(root, name) for name in ("training", "validation", "test")}
    print("| W | signature | training+validation windows | of them with another label's signature (error floor) | test windows | test signatures seen in training+validation | of those, majority label right |")
    print("|---|---|---|---|---|---|---|")
    for window in sizes:
        for kind in ("classes", "structure"):
            seen = list(windows(splits["training"], window, kind)) + list(windows(splits["validation"], window, kind))
            labels = collections.defaultdict(collections.Counter)
            for label, signature in seen:
                labels[signature][label] += 1
            floor = sum(sum(c.values()) - max(c.values()) for c in labels.values())
            test = list(windows(splits["test"], window, kind))
            known = [(label, labels[signature]) for label, signature in test if signature in labels]
            right = sum(1 for label, counts in known if counts.most_common(1)[0][0] == label)
            print(f"| {window} | {kind} | {len(seen)} | {floor} ({floor / len(seen):.1%}) | {len(test)} | "
                  f"{len(known)} | {right} |")


if __name__ == "__main__":
    main()
