#!/usr/bin/env bash
# Where a training step's time goes: `manigraph bench` for the end-to-end model (batch 32 and 64) and the action
# choice on one and two threads, ROUNDS (default 3) interleaved rounds so that a noisy host
# hits every case alike; prints each phase's min-max over the rounds (ms per step).
#   usage: scripts/bench_training_phases.sh [OUT_FILE (default runs/bench_phases/phases.jsonl)]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"
out="${1:-runs/bench_phases/phases.jsonl}"
use_manigraph_binary
configs="${CONFIGS:-configs/maniac_ours_e2e_node_codes.yaml configs/ablations/ours_e2e_node_codes_batch_64.yaml configs/ablations/ours_action_steps_previous_relations.yaml}"
mkdir -p "$(dirname "$out")"
: > "$out"
for round in $(seq 1 "${ROUNDS:-3}"); do
  for config in $configs; do
    for threads in 1 2; do
      result=$("$M" bench --config "$config" --epochs 1 --iterations 10 --skip-per-edge --threads "$threads" 2>/dev/null |
        sed -n 's/^edge_type_speedup: //p')
      printf '{"config":"%s","threads":%s,"round":%s,"result":%s}\n' "$config" "$threads" "$round" "$result" >> "$out"
    done
  done
done
"$MANIGRAPH_PYTHON" - "$out" <<'PY'
import json, sys
rows = {}
for line in open(sys.argv[1]):
    r = json.loads(line)
    res = r["result"]
    values = {"epoch (s)": res["train_epoch_seconds"], "step": res["train_step_ms_mean"]}
    values.update(res["train_step_phases_ms_mean"])
    rows.setdefault((r["config"], r["threads"]), []).append(values)
columns = ["epoch (s)", "step", "batch", "forward", "loss", "backward", "optimizer"]
print("| config, threads | " + " | ".join(columns) + " |")
print("|---" * (len(columns) + 1) + "|")
for (config, threads), runs in rows.items():
    cells = []
    for c in columns:
        lo, hi = min(v[c] for v in runs), max(v[c] for v in runs)
        digits = 2 if c == "epoch (s)" else 1
        cells.append(f"{lo:.{digits}f}" if round(lo, digits) == round(hi, digits) else f"{lo:.{digits}f}-{hi:.{digits}f}")
    print(f"| {config}, {threads} | " + " | ".join(cells) + " |")
PY
