#!/usr/bin/env bash
# The main job: build and pack the FMUs, then drive the default case (the shipped UCS
# case at 2.5 mm, 0.1 m/s, platen friction 0.5) through the FMI 2.0 FMU with fmpy until
# the specimen fails, writing out/ucs-fmu/fmu/result.nc (NetCDF) and summary.json, the
# FMU's outputs (out/ucs-fmu/outputs.csv) and the report's figures (out/ucs-fmu/*.png).
# A second call replaces them (--overwrite: out/ucs-fmu is this job's own folder).
# Extra arguments go to analysis/examples/constant_velocity.py (e.g. --threads 4, --fmi3).
set -euo pipefail
# shellcheck source=scripts/common.sh
. "$(dirname "${BASH_SOURCE[0]}")/common.sh"
# only what the main job needs: the analysis package with fmpy (a venv set up for the
# tests has it too), the Rust build's tools, and the specimen's FMUs (not the servo frame)
ensure_all "$MAIN_EXTRAS"
"$(dirname "${BASH_SOURCE[0]}")/pack-fmu.sh" --no-servo-frame
"$VENV/bin/python" analysis/examples/constant_velocity.py \
    --element-size 2.5e-3 --out out/ucs-fmu --overwrite "$@"
