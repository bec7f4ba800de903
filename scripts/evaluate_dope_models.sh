#!/usr/bin/env bash
# Held-out evaluation of every committed DOPE-contract network (or those named), three ways:
# colour only, RGB-D (slide + pose fit, launch_scripts/config/dope_pose_synthetic.yaml's
# settings) and RGB-D on depth with stereo noise. Writes the JSONs into each model folder
# and prints one table row per model. Usage: bash scripts/evaluate_dope_models.sh [object ...]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=./target/release/manigraph
[[ -x $bin ]] || cargo build --release -p manigraph-cli
objects=("$@")
if [[ ${#objects[@]} -eq 0 ]]; then
    for dir in models/dope-*/; do
        objects+=("$(basename "$dir" | sed 's/^dope-//')")
    done
fi
node_config=launch_scripts/config/dope_pose_synthetic.yaml
echo "| object | colour only: detected / translation / rotation | RGB-D: detected / translation / rotation | RGB-D, stereo noise | CPU per image (RGB-D) |"
echo "|---|---|---|---|---|"
for object in "${objects[@]}"; do
    model=models/dope-$object
    "$bin" vision evaluate-dope --model "$model" --count 300 --json "$model/heldout_evaluation.json" > /dev/null
    "$bin" vision evaluate-dope --model "$model" --count 300 --node-config "$node_config" \
        --json "$model/heldout_evaluation_rgbd.json" > /dev/null
    "$bin" vision evaluate-dope --model "$model" --count 300 --node-config "$node_config" \
        --depth-noise --json "$model/heldout_evaluation_rgbd_noisy.json" > /dev/null
    python3 - "$model" "$object" <<'PY'
import json, sys
model, name = sys.argv[1], sys.argv[2]
def cell(file):
    d = json.load(open(f"{model}/{file}"))
    return (f"{d['detection_rate']:.3f} / {d['translation_cm']['median']:.2f} cm / "
            f"{d['rotation_deg']['median']:.2f} deg"), d['inference_ms_per_image']['median']
colour, _ = cell("heldout_evaluation.json")
rgbd, ms = cell("heldout_evaluation_rgbd.json")
noisy, _ = cell("heldout_evaluation_rgbd_noisy.json")
print(f"| {name} | {colour} | {rgbd} | {noisy} | {ms:.1f} ms |")
PY
done
