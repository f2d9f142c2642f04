#!/usr/bin/env bash
# The whole test suite: Rust (unit, integration, doc tests) and Python (pytest in a venv that
# this script creates). Run from anywhere; needs only cargo and python3 on the machine.
set -euo pipefail
cd "$(dirname "$0")/.."

echo "== cargo test (workspace default members)"
cargo test --workspace --exclude bb-py

echo "== building the bb binary for the Python tests"
cargo build --release -p bb-cli

echo "== python venv"
if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
fi
.venv/bin/python -m pip install --quiet --disable-pip-version-check --upgrade pip
.venv/bin/python -m pip install --quiet --disable-pip-version-check -r python/requirements-test.txt

echo "== building the bbcore extension into the venv (maturin)"
VIRTUAL_ENV="$PWD/.venv" PATH="$PWD/.venv/bin:$PATH" .venv/bin/maturin develop --release --quiet

echo "== stubs against the extension (mypy.stubtest)"
.venv/bin/python -m mypy.stubtest bbcore._bbcore

echo "== pytest"
BB_BIN="$PWD/target/release/bb" .venv/bin/python -m pytest python/tests
