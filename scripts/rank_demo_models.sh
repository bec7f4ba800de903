#!/usr/bin/env bash
# Ranks trained MANIAC models on saved demonstration graphs (`evaluate-demos --save-graphs`):
# every model scores the very same keyframe graphs, so a choice made with the perception
# networks in the loop costs one perception run, not one per model.
#   usage: scripts/rank_demo_models.sh GRAPHS_JSON OUT_DIR MODEL_DIR...
# Writes OUT_DIR/<model name>.json per model and prints the table (best per window first).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"
graphs="$1"; out="$2"; shift 2
[ "$#" -gt 0 ] || { echo "usage: $0 GRAPHS_JSON OUT_DIR MODEL_DIR..." >&2; exit 2; }
use_manigraph_binary
mkdir -p "$out"
for model in "$@"; do
  name="$(echo "$model" | sed 's#^\./##; s#/$##; s#/#_#g')"
  RUST_LOG=warn "$M" evaluate-demos --model "$model" --graphs "$graphs" \
    --json "$out/$name.json" > "$out/$name.log" 2>&1 \
    || { echo "$model: failed, see $out/$name.log" >&2; exit 1; }
done
"$MANIGRAPH_PYTHON" - "$out" <<'PY'
import json, pathlib, sys
rows = []
for path in sorted(pathlib.Path(sys.argv[1]).glob("*.json")):
    report = json.loads(path.read_text())
    per = {a["action"]: a["window_accuracy"] for a in report["per_action"]}
    model = report["model"]
    model = " + ".join(model) if isinstance(model, list) else model
    rows.append((report["accuracy"], report["demonstration_accuracy"], model, per))
rows.sort(key=lambda r: (-r[0], -r[1], r[2]))
actions = list(rows[0][3]) if rows else []
print("| model | per window | per demonstration | " + " | ".join(actions) + " |")
print("|---" * (3 + len(actions)) + "|")
for acc, demo, model, per in rows:
    cells = " | ".join(f"{per[a]:.2f}" for a in actions)
    print(f"| {model} | {acc:.3f} | {demo:.3f} | {cells} |")
PY
