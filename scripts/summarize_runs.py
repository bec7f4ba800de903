"""Summarises scripts/experiments.sh runs: median and min-max over seeds of the test metrics.

Usage: summarize_runs.py RUNS_DIR  -> prints Markdown tables (stdlib only).
"""

import pathlib
import statistics
import sys

from summarize_sweep import read_json, read_training_record, run_dir  # name a file they cannot read


def cell(values):
    if not values:
        return "-"
    med = statistics.median(values)
    if len(values) == 1:
        return f"{med:.3f}"
    return f"{med:.3f} ({min(values):.3f}-{max(values):.3f})"


def main() -> int:
    root = run_dir(sys.argv, "summarize_runs.py RUNS_DIR")
    groups = {}
    for test in sorted(root.glob("*/*/w*/seed*/test.json")):
        seed_dir = test.parent
        variant, mode, window = seed_dir.parts[-4], seed_dir.parts[-3], seed_dir.parts[-2]
        data = read_json(test)
        val = read_training_record(seed_dir / "validation.json")
        groups.setdefault((variant, mode, window), []).append((data, val))
    print("| variant | windows | W | seeds | accuracy | weighted F1 | weighted P | weighted R | macro F1 | top-3 | val weighted F1 | AUC | AP | nodes exact | nodes +-1 | node classes | touching F1 | epochs |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for (variant, mode, window), runs in sorted(groups.items()):
        get = lambda f: [f(d) for d, _ in runs if f(d) is not None]
        rec = lambda k: (lambda d: d.get("reconstruction", {}).get(k) if d.get("reconstruction") else None)
        # Test reports written before the relation F1 existed have none ("-").
        touching = lambda d: ((d.get("reconstruction") or {}).get("relation_f1") or {}).get("touching")
        within = lambda tol: (lambda d: d["reconstruction"]["nodes_within"][tol] if d.get("reconstruction") else None)
        print(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |".format(
                variant,
                mode,
                window[1:],
                len(runs),
                cell(get(lambda d: d.get("accuracy"))),
                cell(get(lambda d: d["weighted"]["f1"] if "weighted" in d else None)),
                cell(get(lambda d: d["weighted"]["precision"] if "weighted" in d else None)),
                cell(get(lambda d: d["weighted"]["recall"] if "weighted" in d else None)),
                cell(get(lambda d: d["macro"]["f1"] if "macro" in d else None)),
                cell(get(lambda d: d.get("top3_accuracy"))),
                # A refit trained on the validation windows: its validation score is no score.
                cell([v["validation"].get("weighted_f1") for _, v in runs
                      if v["validation"].get("weighted_f1") is not None and v["validation"].get("held_out", True)]),
                cell(get(rec("auc"))),
                cell(get(rec("ap"))),
                cell(get(within("0"))),
                cell(get(within("1"))),
                cell(get(rec("node_class_accuracy"))),
                cell(get(touching)),
                cell([float(v["best_epoch"]) for _, v in runs]),
            )
        )
    print()
    print("Seed ensembles (mean of the seeds' probabilities):")
    print()
    print("| variant | W | val accuracy | val weighted F1 | test accuracy | test weighted F1 | test weighted P | test weighted R | test macro F1 | test top-3 |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for test in sorted(root.glob("*/demo-bounded/w*/ensemble_test.json")):
        group = test.parent
        t = read_json(test)
        val_file = group / "ensemble_validation.json"
        v = read_json(val_file) if val_file.exists() else None
        val = f"{v['accuracy']:.3f} | {v['weighted']['f1']:.3f}" if v else "- (trained on) | -"
        print(
            f"| {group.parts[-3]} | {group.parts[-1][1:]} | {val} | "
            f"{t['accuracy']:.3f} | {t['weighted']['f1']:.3f} | {t['weighted']['precision']:.3f} | "
            f"{t['weighted']['recall']:.3f} | {t['macro']['f1']:.3f} | {t['top3_accuracy']:.3f} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
