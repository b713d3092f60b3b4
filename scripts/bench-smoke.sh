#!/usr/bin/env bash
# CI smoke run of the peer benchmarks: tiny sizes, agreement only (no speed claims).
#
# Creates (or reuses) the peers' Python venv at $ARIS_BENCH_VENV (default target/bench-venv:
# numpy, scipy, control, threadpoolctl via pip), builds aris in release, runs every workload
# on aris and on its peers (numpy, scipy, python-control; the C kernels when gcc exists) and
# fails (exit 1) if any peer disagrees with aris beyond the stated tolerances.
# Needs python3 (with venv) and network access to the package registry on the first run.
set -euo pipefail
cd "$(dirname "$0")/.."
exec python3 bench/peers.py --smoke "$@"
