#!/usr/bin/env python3
"""Scores the online demo's printed predictions against the labels of an offline test report.

The demo (`bash launch_scripts/demo_maniac.sh`) replays the MANIAC test split in order and
`gnn_predictor` prints one `prediction ... action=NAME confidence=...` line per window. The
offline report of the same model (`manigraph evaluate ... --split test --with-predictions`)
lists the same windows in the same order with their labels. This prints how many online
actions equal the offline ones and the online accuracy.

Usage:
    bash launch_scripts/demo_maniac.sh > DEMO.log
    manigraph evaluate --model models/maniac-ours-refit-w4 --dataset maniac \
        --root ../shared/datasets/maniac --split test --with-predictions --json REPORT.json
    python3 scripts/score_demo_log.py DEMO.log REPORT.json
"""
import json
import re
import sys

PREDICTION = re.compile(r"\] prediction stamp=\S+ action=(.+?) confidence=")


def main():
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    log_path, report_path = sys.argv[1:]
    with open(log_path) as file:
        online = [m.group(1) for m in map(PREDICTION.search, file) if m]
    with open(report_path) as file:
        report = json.load(file)
    if "predictions" not in report:
        raise SystemExit(f"{report_path}: no window predictions (evaluate with --with-predictions)")
    labels = report["labels"]
    offline = [labels[p["predicted"]] for p in report["predictions"]]
    truth = [labels[p["label"]] for p in report["predictions"]]
    if not online:
        raise SystemExit(f"{log_path}: no `prediction` lines (print_predictions off?)")
    if len(online) != len(truth):
        raise SystemExit(f"{log_path}: {len(online)} predictions, {report_path}: {len(truth)} windows")
    same = sum(a == b for a, b in zip(online, offline))
    right = sum(a == b for a, b in zip(online, truth))
    print(json.dumps({"windows": len(truth), "online_equals_offline": same,
                      "online_accuracy": right / len(truth),
                      "offline_accuracy": report["accuracy"]}))


if __name__ == "__main__":
    main()
