#!/usr/bin/env bash
# The project's one test command (the README's): every test, with what they need installed.
#
#   bash scripts/test.sh            # extra arguments go to `cargo test --workspace`
#
# 1. A Python environment for the cross-checks against independent Python implementations
#    (pyuff for the UFF files), made or reused by scripts/pyenv.sh in target/pyenv (packages
#    from scripts/requirements-dev.txt, through pip from the registry). Set ARIS_SKIP_PYTHON=1
#    to run without it: the Python cross-checks then say SKIPPED instead of failing.
# 2. `cargo test --workspace --locked`.
# 3. The Python package `aris` (scripts/python-test.sh): its wheel built with maturin into the
#    same environment, then its pytest suite (against the debug binary's JSON; Dask on a
#    LocalCluster). Skipped with ARIS_SKIP_PYTHON=1.
# 4. The benchmark script's smoke run (bench/peers.py --smoke): tiny sizes, every peer (numpy,
#    scipy, python-control, the C kernels) checked to agree with aris; no speed claims. It
#    reuses the debug build of step 2 and the environment of step 1. Skipped with
#    ARIS_SKIP_PYTHON=1.
# 4. The Python package's pytest suite (scripts/python-test.sh: maturin wheel into the
#    environment of step 1, then pytest). Skipped with ARIS_SKIP_PYTHON=1.
# 5. The web studio's browser test (scripts/browser-test.sh: installs Debian's chromium with
#    apt-get and playwright-core with npm when missing, drives `aris serve` in headless
#    Chromium). Set ARIS_SKIP_BROWSER=1 to run without it.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "${ARIS_SKIP_PYTHON:-0}" = 1 ]; then
    echo "test: ARIS_SKIP_PYTHON=1: Python cross-checks will be skipped" >&2
    unset ARIS_PYTHON
else
    ARIS_PYTHON="$(sh scripts/pyenv.sh)"
    export ARIS_PYTHON
    echo "test: Python cross-checks with $ARIS_PYTHON" >&2
fi
echo "== cargo test --workspace"
cargo test --workspace --locked "$@"
if [ "${ARIS_SKIP_PYTHON:-0}" != 1 ]; then
    echo "== scripts/python-test.sh (the Python package aris: wheel, pytest)"
    bash scripts/python-test.sh
fi
if [ "${ARIS_SKIP_PYTHON:-0}" != 1 ]; then
    echo "== bench/peers.py --smoke (agreement of aris with its peers)"
    ARIS_BENCH_VENV="$(dirname "$(dirname "$ARIS_PYTHON")")" ARIS_BENCH_PROFILE=dev \
        "$ARIS_PYTHON" bench/peers.py --smoke
fi
if [ "${ARIS_SKIP_BROWSER:-0}" != 1 ]; then
    echo "== scripts/browser-test.sh (the web studio in headless Chromium)"
    bash scripts/browser-test.sh
else
    echo "test: ARIS_SKIP_BROWSER=1: the browser test is skipped" >&2
fi
