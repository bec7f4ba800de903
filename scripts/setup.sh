#!/usr/bin/env bash
# Installs what manigraph needs on a fresh Debian 12 machine (idempotent, cached in
# $MANIGRAPH_CACHE, default ~/.cache/manigraph) and builds the workspace in release mode.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"

if [ ! -d "$MANIGRAPH_SHARED/datasets" ]; then
  log "shared data not found at $MANIGRAPH_SHARED (set MANIGRAPH_SHARED)"
  exit 1
fi
command -v cargo >/dev/null || { log "cargo not found: install the Rust toolchain (1.95)"; exit 1; }

# Python test virtualenv, rebuilt when the pinned requirements change.
mkdir -p "$MANIGRAPH_CACHE"
requirements="$REPO_ROOT/scripts/requirements-test.txt"
stamp="$MANIGRAPH_CACHE/venv/.requirements.sha256"
want="$(sha256sum "$requirements" | cut -d' ' -f1)"
if [ ! -x "$MANIGRAPH_PYTHON" ] || [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  log "creating the test virtualenv in $MANIGRAPH_CACHE/venv"
  rm -rf "$MANIGRAPH_CACHE/venv"
  python3 -m venv "$MANIGRAPH_CACHE/venv"
  "$MANIGRAPH_PYTHON" -m pip install --quiet --disable-pip-version-check -r "$requirements"
  echo "$want" > "$stamp"
fi

# libtorch for tch: the CPU parts of the PyPI torch wheel (no CUDA packages beyond the two
# small runtime libraries libtorch_cpu links), pinned to what tch 0.26 expects.
TORCH_VERSION=2.13.0
libtorch_dir="$MANIGRAPH_CACHE/libtorch-$TORCH_VERSION"
if [ ! -f "$libtorch_dir/torch/lib/libtorch_cpu.so" ]; then
  log "installing libtorch $TORCH_VERSION (PyPI torch wheel, ~530 MB download) into $libtorch_dir"
  rm -rf "$libtorch_dir.partial"
  python3 -m pip install --quiet --disable-pip-version-check --no-cache-dir --no-deps \
    --target "$libtorch_dir.partial" \
    "torch==$TORCH_VERSION" nvidia-cuda-runtime==13.0.96 nvidia-cuda-cupti==13.0.85
  mv "$libtorch_dir.partial" "$libtorch_dir"
fi
mkdir -p "$REPO_ROOT/.deps"
ln -sfn "$libtorch_dir/torch" "$REPO_ROOT/.deps/libtorch"

# ONNX Runtime for `ort` (load-dynamic): the shared library of the PyPI wheel, no CDN.
ORT_VERSION=1.31.1
ort_dir="$MANIGRAPH_CACHE/onnxruntime-$ORT_VERSION"
if [ ! -f "$ort_dir/onnxruntime/capi/libonnxruntime.so.$ORT_VERSION" ]; then
  log "installing ONNX Runtime $ORT_VERSION (PyPI wheel) into $ort_dir"
  rm -rf "$ort_dir.partial"
  python3 -m pip install --quiet --disable-pip-version-check --no-deps \
    --target "$ort_dir.partial" "onnxruntime==$ORT_VERSION"
  mv "$ort_dir.partial" "$ort_dir"
fi
ln -sfn "$ort_dir/onnxruntime/capi" "$REPO_ROOT/.deps/onnxruntime"

# A font for the PNG plots (confusion matrices, training curves).
if [ ! -f /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf ]; then
  log "installing fonts-dejavu-core"
  apt-get update -qq && apt-get install -y -qq fonts-dejavu-core >/dev/null
fi

# librealsense for realsense-rust (camera_driver), from the pyrealsense2 wheel.
bash "$REPO_ROOT/scripts/setup_realsense.sh"

# ROS 2 peers (rclpy, rosbags) and our msgs/ built with rosidl, for the interop tests.
bash "$REPO_ROOT/scripts/setup_ros.sh"

log "building the workspace (release)"
cargo build --release --workspace --quiet
log "setup done"
