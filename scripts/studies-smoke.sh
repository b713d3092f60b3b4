#!/usr/bin/env bash
# CI smoke run of the study benchmark (bench/studies.py): 200 hydraulic-rig designs × 50
# frequencies, aris (release example `study_bench`) beside numpy on the same samples;
# agreement only, no speed claim. Exit 1 if a numpy peer disagrees with aris.
# Needs numpy: $ARIS_PYTHON, or target/pyenv (scripts/pyenv.sh makes it), or python3's own.
set -euo pipefail
cd "$(dirname "$0")/.."
py="${ARIS_PYTHON:-}"
if [ -z "$py" ] && [ -x target/pyenv/bin/python ]; then py=target/pyenv/bin/python; fi
exec "${py:-python3}" bench/studies.py --smoke "$@"
