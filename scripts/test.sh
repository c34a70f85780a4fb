#!/usr/bin/env bash
# The tests: formatting, lints (which check the bench too), release build, the test suite
# (release mode), packing the FMUs, and the analysis package's pytest suite (result files the release
# binary writes, the FMUs driven by fmpy, the example masters).
# Sets up what it needs on a fresh machine; exits non-zero when anything fails.
set -euo pipefail
# shellcheck source=scripts/common.sh
. "$(dirname "${BASH_SOURCE[0]}")/common.sh"
# every "== stage" line says when it starts, in seconds since this script began, so that a
# log of a cold run shows where its time goes
SECONDS=0
stage() { echo "== [${SECONDS} s] $*"; }
stage "set-up (Debian packages, Rust, the virtual environment, CMake)"
ensure_all
ensure_venv
ensure_offscreen_gl
ensure_gmsh_libs
# the one-node SLURM of analysis/tests/test_slurm.py (scripts/slurm-local.sh starts it)
ensure_packages slurm-wlm munge

stage "cargo fmt --all --check"
cargo fmt --all --check
stage "cargo clippy --workspace --all-targets --release -- -D warnings"
cargo clippy --workspace --all-targets --release -- -D warnings
stage "${CARGO_BUILD[*]}"
"${CARGO_BUILD[@]}"
stage "pack the FMUs (target/fmu)"
"$VENV/bin/python" scripts/pack_fmu.py target/release/libfdem_fmu.so \
    target/release/fdem-fmu-describe target/fmu
pack_servo_frame target/fmu
if has_nextest; then
    stage "cargo nextest run --workspace --release"
    cargo nextest run --workspace --release
else
    stage "cargo test --workspace --release"
    cargo test --workspace --release
fi
# pytest-xdist: one worker per core (FDEM_PYTEST_WORKERS overrides; 0 runs them in this
# process), each test file on one worker, so that a file's fixtures run once
PYTEST_WORKERS=${FDEM_PYTEST_WORKERS:-auto}
stage "pytest -n $PYTEST_WORKERS analysis/tests (on files written by target/release/fdem and the FMUs)"
FDEM_BIN="$PWD/target/release/fdem" FDEM_FMU="$PWD/target/fmu/FdemSpecimen.fmu" \
    "$VENV/bin/python" -m pytest -q --durations=25 -n "$PYTEST_WORKERS" --dist loadfile \
    analysis/tests
stage "all tests passed"
