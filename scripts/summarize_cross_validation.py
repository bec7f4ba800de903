"""Tabulates a scripts/cross_validate.sh run: per candidate, the out-of-fold windows of all
folds pooled into one confusion matrix per seed, and its accuracy, weighted and macro F1
(mean (min-max) over seeds) and per-action recall; best epochs give the refit's epoch count;
then the windows of the first candidate's six largest confusions, summed over seeds, for all.
An ensemble's folds (scripts/cross_validate_ensemble.sh) have no best epoch: '-'. Each fold's
checkpoint is its best epoch on the very fold it is scored on, so beside the accuracy stands
the accuracy with each fold read at the epoch the other folds of its seed choose
(scripts/cv_selection_bias.py), which no held-out window chose ('-' for ensembles and
fixed-epoch runs).

Usage: summarize_cross_validation.py CV_DIR  -> Markdown tables, best mean weighted F1 first
(stdlib only). `confusion[true][predicted]`, as `manigraph evaluate` writes it.
"""

import pathlib
import statistics
import sys

from cv_selection_bias import pooled as pooled_reading, seed_readings
from summarize_sweep import cell, read_json, read_training_record, run_dir  # as in the sweep tables


def scores(confusion):
    """Accuracy, weighted F1, macro F1 and per-class recall of one confusion matrix (over
    the labels present as truth or prediction, as `manigraph evaluate` does)."""
    n = len(confusion)
    total = sum(map(sum, confusion))
    support = [sum(row) for row in confusion]
    predicted = [sum(confusion[t][p] for t in range(n)) for p in range(n)]
    f1s, recalls = [], []
    for c in range(n):
        tp = confusion[c][c]
        precision = tp / predicted[c] if predicted[c] else 0.0
        recall = tp / support[c] if support[c] else 0.0
        f1s.append(2 * precision * recall / (precision + recall) if precision + recall else 0.0)
        recalls.append(recall)
    present = [c for c in range(n) if support[c] or predicted[c]]
    return {
        "accuracy": sum(confusion[c][c] for c in range(n)) / total,
        "weighted_f1": sum(f1s[c] * support[c] for c in range(n)) / total,
        "macro_f1": statistics.mean(f1s[c] for c in present),
        "recall": recalls,
        "windows": total,
    }


CONFUSION_COLUMNS = 6


def added(total, confusion):
    """`total + confusion` cell by cell (`confusion` alone when `total` is None)."""
    if total is None:
        return [list(row) for row in confusion]
    return [[a + b for a, b in zip(r, s)] for r, s in zip(total, confusion)]


def largest_confusions(confusion, count):
    """The `count` largest off-diagonal cells as (true, predicted), largest first (ties in
    label order)."""
    n = len(confusion)
    off = [(-confusion[t][p], t, p) for t in range(n) for p in range(n) if t != p]
    return [(t, p) for _, t, p in sorted(off)[:count]]


def pooled(seed_dir):
    """The summed confusion of every fold of one seed, the labels, the number of folds and
    the best epochs (none for an ensemble of scripts/cross_validate_ensemble.sh)."""
    confusion, labels, epochs = None, None, []
    reports = sorted(seed_dir.glob("fold*/held_out.json"))
    if not reports:
        return None, None, 0, []
    manifest = read_json(reports[0].parent / "manifest.json")
    if len(reports) < manifest["training"]["cross_validation_folds"]:
        return None, None, 0, []  # still running: a partial pool would not be comparable
    for fold in reports:
        report = read_json(fold)
        labels = labels or report["labels"]
        if report["labels"] != labels:
            raise SystemExit(f"{fold}: labels differ from the other folds")
        m = report["confusion"]
        confusion = added(confusion, m)
        log = fold.parent / "validation.json"
        if log.exists():
            epochs.append(read_training_record(log)["best_epoch"])
    return confusion, labels, len(reports), epochs


def nested_accuracy(seed_dir):
    """The pooled held-out accuracy of one seed's folds, each read in its training log at the
    epoch the other folds choose; None for an ensemble, a fixed-epoch run or a single fold."""
    folds = sorted(p.parent for p in seed_dir.glob("fold*/held_out.json"))
    if len(folds) < 2:
        return None
    for fold in folds:
        log, manifest = fold / "training_log.csv", fold / "manifest.json"
        if not log.exists() or not manifest.exists():
            return None
        if read_json(manifest)["training"].get("fixed_epochs", 0) > 0:
            return None
    # Column 5: each fold's accuracy at the epoch the other folds choose.
    return pooled_reading(seed_readings(seed_dir), 5)


def main() -> int:
    root = run_dir(sys.argv, "summarize_cross_validation.py CV_DIR")
    rows = []
    for candidate in sorted(p for p in root.iterdir() if p.is_dir()):
        per_seed, labels, epochs, folds, total = [], None, [], set(), None
        for seed_dir in sorted(candidate.glob("seed*")):
            confusion, labels, fold_count, seed_epochs = pooled(seed_dir)
            if confusion is None:
                continue
            per_seed.append(scores(confusion))
            per_seed[-1]["nested_accuracy"] = nested_accuracy(seed_dir)
            total = added(total, confusion)
            epochs += seed_epochs
            folds.add(fold_count)
        if per_seed:
            rows.append((statistics.mean(s["weighted_f1"] for s in per_seed), candidate.name, per_seed, labels, epochs, folds, total))
    rows.sort(key=lambda r: -r[0])
    print("| candidate | seeds | folds | out-of-fold windows | accuracy | weighted F1 | macro F1 | best epochs (median) | accuracy at the other folds' epochs |")
    print("|---|---|---|---|---|---|---|---|---|")
    for _, name, per_seed, _, epochs, folds, _ in rows:
        metric = lambda k: [s[k] for s in per_seed]
        nested = metric("nested_accuracy")
        print(f"| {name} | {len(per_seed)} | {'/'.join(map(str, sorted(folds)))} | {per_seed[0]['windows']} | "
              f"{cell(metric('accuracy'))} | {cell(metric('weighted_f1'))} | {cell(metric('macro_f1'))} | "
              f"{format(statistics.median(epochs), 'g') if epochs else '-'} | "
              f"{cell(nested) if None not in nested else '-'} |")
    if rows:
        labels = rows[0][3]
        print()
        print("| candidate | " + " | ".join(labels) + " |")
        print("|---|" + "---|" * len(labels))
        for _, name, per_seed, _, _, _, _ in rows:
            recall = [statistics.mean(s["recall"][c] for s in per_seed) for c in range(len(labels))]
            print(f"| {name} | " + " | ".join(f"{r:.2f}" for r in recall) + " |")
        # The confusions that cost the first candidate most, in the same columns for all.
        cells = largest_confusions(rows[0][6], CONFUSION_COLUMNS)
        print()
        print("| candidate (windows summed over every seed and fold) | "
              + " | ".join(f"{labels[t]} read as {labels[p]}" for t, p in cells) + " |")
        print("|---|" + "---|" * len(cells))
        for row in rows:
            total = row[6]
            print(f"| {row[1]} | " + " | ".join(str(total[t][p]) for t, p in cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
