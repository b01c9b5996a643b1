#!/usr/bin/env bash
# Python package gate: build and install `rodbox` into a virtual environment with the documented
# command (`pip install ./python`), then run its pytest suite (python/tests).
#
# The venv (target/py-venv) is reused between runs, and the extension builds into the root's
# target/ (the same release profile as the CLI's): registry crates and workspace crates already
# built by `cargo build --release` are reused, and a second run only recompiles what changed. Needs python3 (>= 3.9) with pip and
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
# pip builds in-tree and maturin runs cargo: point it at the root's target directory
export CARGO_TARGET_DIR="$PWD/target"
t0=$(date +%s)
"$PY" -m pip install -q ./python pytest numpy
echo "python: built and installed rodbox in $(( $(date +%s) - t0 )) s"
# GrainLearning drives rodbox in one test, pandas backs Result.to_dataframe; without them those
# tests are skipped with their reason.
# one resolver call for both, so that pandas is one that works with GrainLearning's numpy < 2
if ! "$PY" -m pip install -q grainlearning pandas; then
  echo "warning: could not install grainlearning; its test will be skipped"
  "$PY" -m pip install -q pandas || echo "warning: could not install pandas; the DataFrame test will be skipped"
fi
t0=$(date +%s)
"$PY" -m pytest -q -rs python/tests
echo "python: tests ran in $(( $(date +%s) - t0 )) s"
