#!/usr/bin/env bash
# Hyper-parameter sweep ranked on validation: every candidate of CANDIDATES (lines "name
# key=value ...", see configs/sweeps/) is trained from BASE_CONFIG for each seed, and the
# validation scores are tabulated (mean and min-max over seeds). Nothing here reads the test split.
#   usage: scripts/sweep.sh BASE_CONFIG CANDIDATES OUT_DIR [JOBS (default 2)]
#   WINDOW (default 4) and SEEDS (default "0 1 2") as environment variables.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"
base="$1"; candidates="$2"; out="$3"; jobs="${4:-2}"
use_manigraph_binary
window="${WINDOW:-4}"
seeds="${SEEDS:-0 1 2}"
tasks=()
while read -r name sets; do
  [[ -z "$name" || "$name" == \#* ]] && continue
  for seed in $seeds; do tasks+=("$name $seed $sets"); done
done < "$candidates"
sweep_one() {
  set -euo pipefail
  read -r name seed sets <<<"$1"
  dir="$out/$name/seed$seed"
  [ -f "$dir/validation.json" ] && return 0
  mkdir -p "$out/$name"
  args=()
  for s in $sets; do args+=(--set "$s"); done
  RUST_LOG=warn "$M" train --config "$base" --window "$window" --seed "$seed" --out "$dir" \
    --model-id "sweep-$name-w$window-seed$seed" "${args[@]}" > "$dir.log" 2>&1
  tail -n 1 "$dir.log" | cut -c1-160
}
export -f sweep_one
export out M base window
printf '%s\n' "${tasks[@]}" | xargs -P "$jobs" -I{} bash -c 'sweep_one "$@"' _ {}
"$MANIGRAPH_PYTHON" scripts/summarize_sweep.py "$out"
