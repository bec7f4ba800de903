#!/usr/bin/env bash
# Scores one model on saved demonstration detections (`evaluate-demos --save-detections`)
# with the builder's object tracks at every setting given: the detections are those of one
# perception run, so each setting costs seconds, not a run of the networks.
#   usage: scripts/sweep_object_tracks.sh DETECTIONS_FILE MODEL_DIR OUT_DIR MISSED:CONSECUTIVE[:STILL_MISSED:STILL_DETECTIONS]...
#   e.g.   scripts/sweep_object_tracks.sh runs/detections/validation_networks.cbor \
#            models/maniac-ours-ensemble-w4 runs/tracks 0:1 5:1 15:2 2:1:150:5
# The base is launch_scripts/config/builder_synthetic.yaml (BUILDER_CONFIG overrides) with
# `object_tracks` replaced (the last two numbers, when given, are its `still_objects`).
# Writes OUT_DIR/tracks_<setting with _ for :>.{yaml,json} and prints the table.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"
detections="$1"; model="$2"; out="$3"; shift 3
[ "$#" -gt 0 ] || { echo "usage: $0 DETECTIONS_FILE MODEL_DIR OUT_DIR MISSED:CONSECUTIVE..." >&2; exit 2; }
base="${BUILDER_CONFIG:-launch_scripts/config/builder_synthetic.yaml}"
use_manigraph_binary
mkdir -p "$out"
for setting in "$@"; do
  IFS=: read -r missed consecutive still_missed still_detections <<< "$setting"
  name="tracks_${setting//:/_}"
  still=""
  if [ -n "$still_detections" ]; then
    still=", still_objects: {max_missed_frames: $still_missed, min_detections: $still_detections}"
  fi
  # The base's own object_tracks line (if any) goes; the sweep's goes under `builder:`.
  grep -v '^  object_tracks:' "$base" \
    | sed "s/^builder:\$/builder:\n  object_tracks: {max_missed_frames: $missed, min_consecutive_frames: $consecutive$still}/" \
    > "$out/$name.yaml"
  grep -q "max_missed_frames: $missed," "$out/$name.yaml" \
    || { echo "$base: no top-level 'builder:' line to put object_tracks under" >&2; exit 1; }
  RUST_LOG=warn "$M" evaluate-demos --model "$model" --detections "$detections" \
    --builder-config "$out/$name.yaml" --json "$out/$name.json" > "$out/$name.log" 2>&1 \
    || { echo "$setting: failed, see $out/$name.log" >&2; exit 1; }
done
"$MANIGRAPH_PYTHON" - "$out" "$@" <<'PY'
import json, pathlib, sys
out = pathlib.Path(sys.argv[1])
rows = []
for setting in sys.argv[2:]:
    fields = setting.split(":")
    missed, consecutive = fields[:2]
    still = ":".join(fields[2:]) or "-"
    report = json.loads((out / f"tracks_{setting.replace(':', '_')}.json").read_text())
    per = {a["action"]: a["window_accuracy"] for a in report["per_action"]}
    windows = report["windows"]["n_samples"]
    rows.append((missed, consecutive, still, report["accuracy"], report["demonstration_accuracy"], windows, per))
actions = list(rows[0][6])
print("| max_missed_frames | min_consecutive_frames | still objects (frames:detections) | per window | per demonstration | windows | " + " | ".join(actions) + " |")
print("|---" * (6 + len(actions)) + "|")
for missed, consecutive, still, acc, demo, windows, per in rows:
    cells = " | ".join(f"{per[a]:.2f}" for a in actions)
    print(f"| {missed} | {consecutive} | {still} | {acc:.3f} | {demo:.3f} | {windows} | {cells} |")
PY
