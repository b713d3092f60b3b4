#!/bin/sh
# Creates (or reuses) a Python virtual environment with the packages of
# scripts/requirements-dev.txt and prints its interpreter's path on standard output.
#
#   ARIS_PYTHON="$(scripts/pyenv.sh)" cargo test -p aris --test uff
#
# The environment lives in target/pyenv unless ARIS_PYENV names another directory. Progress
# goes to standard error; the exit status is non-zero if the environment cannot be made.
set -eu
here="$(cd "$(dirname "$0")" && pwd)"
root="$(dirname "$here")"
env_dir="${ARIS_PYENV:-$root/target/pyenv}"
req="$here/requirements-dev.txt"
python="${PYTHON:-python3}"
py="$env_dir/bin/python"
stamp="$env_dir/.aris-requirements"
if [ ! -x "$py" ]; then
    echo "pyenv: creating $env_dir" >&2
    "$python" -m venv "$env_dir" >&2
fi
if [ ! -f "$stamp" ] || ! cmp -s "$req" "$stamp" || ! "$py" -c 'import pyuff, numpy' 2>/dev/null; then
    echo "pyenv: installing $(grep -v '^#' "$req" | tr '\n' ' ')" >&2
    "$py" -m pip install --quiet --disable-pip-version-check -r "$req" >&2
    cp "$req" "$stamp"
fi
echo "$py"
