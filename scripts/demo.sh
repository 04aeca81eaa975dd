#!/usr/bin/env bash
# The main job on the bundled sample recordings: replay, results, events, evaluation, .rrd.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/_venv.sh
out=${OUT:-out/demo}
mkdir -p "$out"

echo "== replay: every sample recording through the default profile"
for rec in recordings/*.mcap; do
  name=$(basename "$rec" .mcap)
  zsd-replay replay "$rec" -o "$out/$name.results.mcap" --jsonl "$out/$name.jsonl" --copy-inputs
  echo
done

echo "== events: what a safety engineer looks at first"
for rec in recordings/*.mcap; do
  zsd-replay events "$rec"
done
echo

echo "== eval: the paper's profile and ours side by side (report in $out/eval)"
zsd-replay eval recordings/ --report "$out/eval"
echo

echo "== view: the false braking at a standstill, as a rerun recording"
zsd-replay view recordings/idle_false_brake.mcap --save "$out/idle_false_brake.rrd"
echo

echo "== batch: the samples as a fleet, with its triage report (open $out/fleet/report/index.html)"
zsd-replay batch recordings/ -o "$out/fleet" --workers 2 --report "$out/fleet/report"
echo

echo "== check: the replays match the expected outputs kept beside the recordings"
zsd-replay check recordings/ --junit "$out/check.xml"
echo
echo "results in $out/: *.results.mcap and *.jsonl per recording, eval/report.md,"
echo "fleet/report/index.html, check.xml (JUnit),"
echo "idle_false_brake.rrd (open it with: .venv/bin/rerun $out/idle_false_brake.rrd)"
