#!/usr/bin/env bash
# Benchmark of the camera-to-prediction node graph on synthetic RealSense bags (README,
# docs/results.md): renders one demonstration of every action at 640x480 (30 fps, and one
# at 90 fps to show the headroom of real-time playback), plays each through
# launch_scripts/pipeline_ground_truth.yaml inside the private network namespace and prints
# per-node rates and latencies (the nodes' stats files) and the probe's image -> graph ->
# prediction latency. Detections come from the ground-truth TEST SOURCE, not a network.
# Usage: bash scripts/bench_pipeline.sh [OUT_DIR]   (default runs/bench_pipeline)
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"
out="${1:-runs/bench_pipeline}"
mkdir -p "$out"
run_one() { # fps action
  local fps="$1" action="$2" rec dir
  rec="synth_${action// /_}_200"
  dir="$out/fps$fps"
  mkdir -p "$dir"
  if [ ! -f "$dir/$rec.bag" ]; then
    ./target/release/manigraph synth --out "$dir" --actions "$action" --seed 200 \
      --width 640 --height 480 --fps "$fps" --python "$MANIGRAPH_PYTHON" 2>/dev/null
  fi
  rm -rf "$dir/$rec.stats"
  MANIGRAPH_STATS_DIR="$dir/$rec.stats" bash scripts/netns.sh ./target/release/manigraph_launch \
    launch_scripts/pipeline_ground_truth.yaml "bag:=$dir/$rec.bag" "truth:=$dir/$rec.truth.json" \
    "recording:=$rec" "report:=$dir/$rec.report.json" > "$dir/$rec.log" 2>&1
}
for action in chopping cutting hiding pushing "put on top" stirring "take down" uncover; do
  log "30 fps: $action"
  run_one 30 "$action"
done
log "90 fps: put on top"
run_one 90 "put on top"
python3 - "$out" <<'PY'
import json, pathlib, statistics, sys
out = pathlib.Path(sys.argv[1])
nodes = ["camera_driver", "ground_truth_detections", "sync_listener", "scene_graph_builder", "gnn_predictor"]
summary = {}
for fps_dir in sorted(out.glob("fps*")):
    reports = sorted(fps_dir.glob("*.report.json"))
    rows = {n: [] for n in nodes}
    probe = []
    for report_path in reports:
        report = json.loads(report_path.read_text())
        probe.append(report)
        stats_dir = report_path.with_name(report_path.name.replace(".report.json", ".stats"))
        for n in nodes:
            p = stats_dir / f"{n}.json"
            if p.exists():
                rows[n].append(json.loads(p.read_text()))
    fps = fps_dir.name
    frames = sum(r["truth_frames"] for r in probe)
    graphs = sum(r["graphs"] for r in probe)
    matched = sum(r["relations"]["matched"] for r in probe)
    rates = [r["graph_rate_hz"] for r in probe if r["graph_rate_hz"]]
    g50 = [r["image_to_graph"]["p50_us"] for r in probe if r["image_to_graph"]]
    g99 = [r["image_to_graph"]["p99_us"] for r in probe if r["image_to_graph"]]
    p50 = [r["image_to_prediction"]["p50_us"] for r in probe if r["image_to_prediction"]]
    print(f"== {fps}: {len(probe)} demonstrations, {frames} frames, {graphs} graphs, "
          f"{matched} match the ground truth ({matched / max(graphs, 1):.3f})")
    print(f"   end to end: graphs at {statistics.median(rates):.1f} Hz (median over demonstrations); "
          f"image -> graph p50 {statistics.median(g50) / 1000:.2f} ms, p99 {max(g99) / 1000:.2f} ms (worst); "
          f"image -> prediction p50 {statistics.median(p50) / 1000:.2f} ms" if p50 else "")
    node_rows = {}
    for n in nodes:
        if not rows[n]:
            continue
        lat = [r["latency"]["p50_us"] for r in rows[n] if r["latency"]]
        l99 = [r["latency"]["p99_us"] for r in rows[n] if r["latency"]]
        rate = [r["rate_hz"] for r in rows[n] if r["rate_hz"]]
        node_rows[n] = {"p50_ms": statistics.median(lat) / 1000 if lat else None,
                        "p99_ms": max(l99) / 1000 if l99 else None,
                        "rate_hz": statistics.median(rate) if rate else None}
        r = node_rows[n]
        print(f"   {n:24s} processing p50 {r['p50_ms']:.3f} ms  p99 {r['p99_ms']:.3f} ms  "
              f"rate {r['rate_hz'] or 0:.1f} Hz")
    summary[fps] = {"frames": frames, "graphs": graphs, "matched": matched,
                    "graph_rate_hz_median": statistics.median(rates),
                    "image_to_graph_p50_ms": statistics.median(g50) / 1000,
                    "image_to_prediction_p50_ms": statistics.median(p50) / 1000 if p50 else None,
                    "nodes": node_rows}
(out / "summary.json").write_text(json.dumps(summary, indent=2))
print(f"summary: {out / 'summary.json'}")
PY
