#!/usr/bin/env bash
# Python package gate: build and install `rodbox` into a virtual environment with the documented
# command (`pip install ./python`), then run its pytest suite (python/tests).
#
# The venv (target/py-venv) and the extension's cargo build (target/py-build) live under target/,
# so a second run reuses both: only changed crates recompile. Needs python3 (>= 3.9) with pip and
# venv, Rust, and the network for pip (maturin, numpy, pytest, grainlearning).
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TERM_COLOR=never PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_NO_INPUT=1
PYTHON="${PYTHON:-python3}"
VENV=target/py-venv
if [ ! -x "$VENV/bin/python" ]; then
  mkdir -p target
  "$PYTHON" -m venv "$VENV"
fi
PY="$VENV/bin/python"
# one cargo target directory for the extension across runs (pip builds in-tree, maturin runs cargo)
export CARGO_TARGET_DIR="$PWD/target/py-build"
t0=$(date +%s)
"$PY" -m pip install -q ./python pytest numpy
echo "python: built and installed rodbox in $(( $(date +%s) - t0 )) s"
# GrainLearning drives rodbox in one test; without it that test is skipped with its reason.
if ! "$PY" -m pip install -q grainlearning; then
  echo "warning: could not install grainlearning; its test will be skipped"
fi
t0=$(date +%s)
"$PY" -m pytest -q -rs python/tests
echo "python: tests ran in $(( $(date +%s) - t0 )) s"
