#!/usr/bin/env bash
# OpenCV's KCF and MIL beside this project's on the same rendered person sequences
# (make-sequence seeds 1-3), scored the same way. Makes its own virtual environment with
# the pinned opencv-contrib-python-headless unless PYTHON names an interpreter that has it.
# Run from the repository root: bash tracking-bench/scripts/opencv_side_by_side.sh
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
work="${WORK:-$(mktemp -d)}"
if [ -z "${PYTHON:-}" ]; then
  python3 -m venv "$work/venv"
  "$work/venv/bin/pip" install -q -r "$here/opencv-requirements.txt"
  PYTHON="$work/venv/bin/python"
fi
cargo build --release -q -p tracking-bench
tb=target/release/tracking-bench
dirs=()
for seed in 1 2 3; do
  d="$work/person-$seed"
  "$tb" make-sequence --kind person --seed "$seed" --out "$d" >/dev/null
  init=$("$PYTHON" -c "import json,sys; print(','.join(str(round(v)) for v in json.load(open(sys.argv[1]))['bboxes_xywh'][0]))" "$d/gt.json")
  for t in kcf mil; do
    "$tb" track --tracker "$t" --frames "$d" --init "$init" >/dev/null
  done
  dirs+=("$d")
done
"$PYTHON" "$here/opencv_side_by_side.py" "${dirs[@]}"
