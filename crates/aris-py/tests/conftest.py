"""Shared fixtures: the repository's examples and the debug command line (the reference)."""

import json
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]
EXAMPLES = ROOT / "examples"
ARIS_BIN = pathlib.Path(os.environ.get("ARIS_BIN", ROOT / "target" / "debug" / "aris"))


def cli_json(*args):
    """`aris ARGS --json` parsed; the binary is the debug build (scripts/python-test.sh)."""
    if not ARIS_BIN.exists():
        pytest.fail(f"{ARIS_BIN} is missing: build it with `cargo build -p aris-cli`")
    out = subprocess.run(
        [str(ARIS_BIN), *map(str, args), "--json"],
        check=True,
        capture_output=True,
        text=True,
    )
    return json.loads(out.stdout)


def cli_fails(*args):
    """`aris ARGS` expected to fail: (exit code, standard error)."""
    out = subprocess.run([str(ARIS_BIN), *map(str, args)], capture_output=True, text=True)
    assert out.returncode != 0, out.stdout
    return out.returncode, out.stderr


def close(a, b, rel=1e-12, path="$"):
    """Recursive comparison of JSON-like values: numbers to `rel` of their size, everything
    else equal. Both sides run the same library code on the same input, and JSON numbers
    round-trip exactly, so `rel` = 1e-12 only absorbs a last-digit difference of a JSON
    writer; a different computation would miss it by far more."""
    if isinstance(a, dict):
        assert isinstance(b, dict), f"{path}: {type(b)}"
        assert set(a) == set(b), f"{path}: keys {sorted(set(a) ^ set(b))}"
        for k in a:
            close(a[k], b[k], rel, f"{path}.{k}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), f"{path}: length {len(a)} vs {len(b)}"
        for k, (x, y) in enumerate(zip(a, b)):
            close(x, y, rel, f"{path}[{k}]")
    elif isinstance(a, bool) or a is None or isinstance(a, str):
        assert a == b, f"{path}: {a!r} vs {b!r}"
    else:
        assert b is not None and not isinstance(b, (str, bool)), f"{path}: {a!r} vs {b!r}"
        assert abs(a - b) <= rel * max(abs(a), abs(b)), f"{path}: {a!r} vs {b!r}"


@pytest.fixture(scope="session")
def examples():
    return EXAMPLES
