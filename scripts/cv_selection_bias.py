#!/usr/bin/env python3
"""How much a cross-validated network's out-of-fold score owes to its checkpoint choice.

`manigraph train` with a fold held out picks its checkpoint (the epoch of the best selection
score, validation weighted F1 for action models) on that same fold, so the pooled out-of-fold
accuracy is read on the windows that chose the epoch. This reads every fold's
training_log.csv (the held-out scores of every epoch) and scores each fold instead at the
epoch the *other* folds of the same seed would have chosen (the best mean selection score
over them; a fold whose run stopped earlier is read at its last epoch), which no held-out
window chose. The difference is the choice's optimism.

usage: scripts/cv_selection_bias.py [--epochs-json FILE] CANDIDATE_DIR [CANDIDATE_DIR ...]
       (each with seed*/fold*/training_log.csv and held_out.json, as scripts/cross_validate.sh
       writes them); --epochs-json writes the epoch each fold is read at,
       {candidate: {seed: {fold: epoch}}}, for scripts/cv_nested_epochs.sh to train to.
"""

import csv
import json
import sys
from pathlib import Path


def read_log(path):
    """Per epoch (1-based, in order): (held-out accuracy, selection score)."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise SystemExit(f"{path}: no epochs")
    for i, row in enumerate(rows, start=1):
        if int(row["epoch"]) != i:
            raise SystemExit(f"{path}: epoch {row['epoch']} at row {i}")
    return [(float(r["validation_accuracy"]), float(r["selection_score"])) for r in rows]


def best_epoch(scores):
    """The first epoch of the highest score (as training keeps the first best)."""
    top = max(scores)
    return scores.index(top) + 1


def nested_epoch(other_logs):
    """The epoch whose selection score, averaged over the other folds, is highest, over the
    epochs every one of them ran."""
    common = min(len(log) for log in other_logs)
    means = [sum(log[e][1] for log in other_logs) / len(other_logs) for e in range(common)]
    return best_epoch(means)


def seed_readings(seed):
    """One seed's folds: [(fold, windows, best epoch, accuracy there, nested epoch, accuracy
    there, held_out.json accuracy)]."""
    folds = sorted(p for p in seed.glob("fold*") if p.is_dir())
    if len(folds) < 2:
        raise SystemExit(f"{seed}: fewer than two folds")
    logs = [read_log(f / "training_log.csv") for f in folds]
    rows = []
    for k, fold in enumerate(folds):
        report = json.loads((fold / "held_out.json").read_text())
        log = logs[k]
        best = best_epoch([s for _, s in log])
        nested = nested_epoch([l for j, l in enumerate(logs) if j != k])
        read_at = min(nested, len(log))
        rows.append(
            (
                fold.name,
                report["n_samples"],
                best,
                log[best - 1][0],
                read_at,
                log[read_at - 1][0],
                report["accuracy"],
            )
        )
    return rows


def candidate_rows(candidate):
    """Per seed: (seed name, its seed_readings)."""
    seeds = sorted(p for p in candidate.glob("seed*") if p.is_dir())
    if not seeds:
        raise SystemExit(f"{candidate}: no seed folders")
    return [(seed.name, seed_readings(seed)) for seed in seeds]


def pooled(rows, column):
    """The window-weighted mean of one column of seed_readings rows."""
    windows = sum(r[1] for r in rows)
    return sum(r[1] * r[column] for r in rows) / windows


def main(argv):
    if len(argv) < 2 or argv[1] in ("-h", "--help"):
        print(__doc__)
        return 0 if len(argv) >= 2 else 2
    epochs_json = None
    if argv[1] == "--epochs-json":
        if len(argv) < 4:
            print(__doc__)
            return 2
        epochs_json, argv = argv[2], argv[:1] + argv[3:]
    read_epochs = {}
    print(
        "| candidate | seed | folds | out-of-fold windows | accuracy at each fold's own best epoch "
        "(held_out.json) | at the epoch the other folds choose | optimism |"
    )
    print("|---|---|---|---|---|---|---|")
    for name in argv[1:]:
        candidate = Path(name)
        all_rows = []
        for seed, rows in candidate_rows(candidate):
            all_rows.extend(rows)
            read_epochs.setdefault(candidate.name, {})[seed] = {r[0]: r[4] for r in rows}
            own, nested, report = pooled(rows, 3), pooled(rows, 5), pooled(rows, 6)
            moves = ", ".join(f"{r[2]}->{r[4]}" for r in rows)
            print(
                f"| {candidate.name} | {seed} | {len(rows)} (epochs {moves}) | "
                f"{sum(r[1] for r in rows)} | {own:.4f} ({report:.4f}) | {nested:.4f} | "
                f"{own - nested:+.4f} |"
            )
        own, nested, report = pooled(all_rows, 3), pooled(all_rows, 5), pooled(all_rows, 6)
        print(
            f"| {candidate.name} | all | {len(all_rows)} | {sum(r[1] for r in all_rows)} | "
            f"{own:.4f} ({report:.4f}) | {nested:.4f} | {own - nested:+.4f} |"
        )
    if epochs_json:
        Path(epochs_json).write_text(json.dumps(read_epochs, indent=1, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
