#!/usr/bin/env bash
# The Python package `aris` (crates/aris-py): builds its abi3 wheel with maturin, installs it
# into the Python environment of scripts/pyenv.sh and runs its pytest suite
# (crates/aris-py/tests: results vs the debug `aris` binary's JSON, bad input, Dask on a
# LocalCluster of two processes).
#
#   bash scripts/python-test.sh            # extra arguments go to pytest
#
# ARIS_PYTHON names the interpreter of an existing environment (as scripts/test.sh sets it);
# otherwise scripts/pyenv.sh makes or reuses one (ARIS_PYENV, default target/pyenv). The wheel
# is built with the dev profile (the same build cache as `cargo test`) into target/wheels.
set -euo pipefail
cd "$(dirname "$0")/.."
py="${ARIS_PYTHON:-$(sh scripts/pyenv.sh)}"
bindir="$(dirname "$py")"
if [ ! -x "$bindir/maturin" ]; then
    echo "python-test: $bindir/maturin is missing: the environment lacks scripts/requirements-dev.txt" >&2
    exit 1
fi
echo "== cargo build -p aris-cli (the reference binary the tests call)"
cargo build -p aris-cli --locked
echo "== maturin build (crates/aris-py, abi3 wheel)"
rm -rf target/wheels
"$bindir/maturin" build --manifest-path crates/aris-py/Cargo.toml --profile dev \
    --interpreter "$py" --out target/wheels --locked --strip
"$py" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps \
    target/wheels/aris-*.whl
echo "== pytest crates/aris-py/tests"
# Run from the tests' directory so `import aris` is the installed wheel, not a source tree.
cd crates/aris-py/tests
ARIS_BIN="$OLDPWD/target/debug/aris" "$py" -m pytest -q -p no:cacheprovider "$@" .
