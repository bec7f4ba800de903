"""Tabulates a scripts/sweep.sh run: validation metrics per candidate, mean (min-max) over seeds.

Usage: summarize_sweep.py SWEEP_DIR  -> a Markdown table, best mean weighted F1 first (stdlib only).
"""

import json
import pathlib
import statistics
import sys


def cell(values):
    return f"{statistics.mean(values):.3f} ({min(values):.3f}-{max(values):.3f})"


def run_dir(argv, usage):
    """The one run folder named on the command line; anything else ends the script with the
    usage line (a missing or wrong argument, not a traceback)."""
    if len(argv) != 2 or argv[1].startswith("-"):
        sys.exit(f"usage: {usage}")
    root = pathlib.Path(argv[1])
    if not root.is_dir():
        sys.exit(f"{root}: not a folder (usage: {usage})")
    return root


def read_json(path):
    """A report file's JSON; a file that cannot be read ends the script naming it."""
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        sys.exit(f"{path}: cannot read it as JSON ({e})")


def read_training_record(path):
    """A seed's validation.json, checked to be the record `manigraph train` writes."""
    record = read_json(path)
    if "validation" not in record or "best_epoch" not in record:
        sys.exit(f"{path}: not the validation.json that `manigraph train` writes "
                 "(no 'validation' or 'best_epoch'; overwritten by `manigraph evaluate --json`?)")
    return record


def main() -> int:
    root = run_dir(sys.argv, "summarize_sweep.py SWEEP_DIR")
    rows = []
    for candidate in sorted(p for p in root.iterdir() if p.is_dir()):
        reports = [read_training_record(f) for f in sorted(candidate.glob("seed*/validation.json"))]
        if not reports:
            continue
        metric = lambda k: [r["validation"][k] for r in reports]
        rows.append((statistics.mean(metric("weighted_f1")), candidate.name, reports, metric))
    print("| candidate | seeds | val accuracy | val weighted F1 | val macro F1 | best epochs |")
    print("|---|---|---|---|---|---|")
    for _, name, reports, metric in sorted(rows, key=lambda r: -r[0]):
        epochs = " / ".join(str(r["best_epoch"]) for r in reports)
        print(f"| {name} | {len(reports)} | {cell(metric('accuracy'))} | {cell(metric('weighted_f1'))} | {cell(metric('macro_f1'))} | {epochs} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
