#!/usr/bin/env bash
# The whole test suite: system packages, venv, lint, types, tests, regression check.
set -euo pipefail
cd "$(dirname "$0")/.."

# Debian packages the tests use (real video streams via ffmpeg; the rerun web viewer in a
# headless browser via chromium, driven by playwright from the dev extras).
missing=()
command -v ffmpeg >/dev/null 2>&1 || missing+=(ffmpeg)
[ -x /usr/bin/chromium ] || missing+=(chromium)
if [ ${#missing[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ]; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
  else
    echo "scripts/test.sh: please install: ${missing[*]} (apt-get install -y ${missing[*]})" >&2
    exit 1
  fi
fi

source scripts/_venv.sh

echo "== ruff"
ruff check .
ruff format --check .
echo "== mypy"
mypy
echo "== pytest"
python -m pytest -q
echo "== regression: replay recordings/ and compare with their expected outputs"
zsd-replay check recordings/
