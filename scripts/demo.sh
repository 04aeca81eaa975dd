#!/usr/bin/env bash
# The main job on the bundled samples: the detector over a real clip, the state timeline.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/_venv.sh
out=${OUT:-out/demo}
mkdir -p "$out"
echo "== detect: real dashcam clip (tests/data), both profiles"
for profile in paper default; do
  zsd-replay detect tests/data/dashcam_highway_1280x720.mp4 --profile "$profile" \
    --jsonl "$out/dashcam_$profile.jsonl"
  echo
done
echo "results in $out/"
