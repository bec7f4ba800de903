"""How much of MANIAC's adjacency the nodes alone decide.

Reads a `manigraph dataset export --window 1` (one keyframe graph per window, as the model
sees them) and counts the keyframes in which every pair of objects has an edge (touching
or no connection). Where all are complete, a decoder that gets the nodes right gets the
spatial adjacency right for free, so the adjacency AUC mostly measures the nodes and the
relation types (touching F1) measure the rest.

Usage:
    manigraph dataset export --dataset maniac --root ../shared/datasets/maniac --window 1 --out DIR
    python3 scripts/maniac_complete_graphs.py DIR
"""
import collections
import json
import os
import sys


def main():
    root = sys.argv[1]
    with open(os.path.join(root, "index.json")) as file:
        index = json.load(file)
    complete = collections.Counter()
    total = collections.Counter()
    touching = collections.Counter()
    pairs_total = collections.Counter()
    for entry in index["graphs"]:
        with open(os.path.join(root, entry["file"])) as file:
            graph = json.load(file)
        split = entry["file"].split("/")[0]
        n = len(graph["nodes"])
        linked = {frozenset((e["source"], e["target"])) for e in graph["edges"] if e["source"] != e["target"]}
        # Edges are stored in both directions: count unordered pairs.
        touching[split] += len({frozenset((e["source"], e["target"])) for e in graph["edges"] if "touching" in e["relations"]})
        pairs_total[split] += len(linked)
        total[split] += 1
        complete[split] += int(len(linked) == n * (n - 1) // 2)
    print("| split | keyframe graphs | complete (every pair linked) | linked pairs | of them touching |")
    print("|---|---|---|---|---|")
    for split in sorted(total):
        print(f"| {split} | {total[split]} | {complete[split]} | {pairs_total[split]} | "
              f"{touching[split]} ({touching[split] / max(pairs_total[split], 1):.1%}) |")


if __name__ == "__main__":
    main()
