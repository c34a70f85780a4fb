#!/usr/bin/env bash
# The main job: build in release, run the uniaxial compression case at 2.5 mm into out/ucs
# (series.csv, summary.json, result.nc) and write its figures into out/ucs/report.
# Extra arguments go to `fdem run` (e.g. --threads 4).
set -euo pipefail
exec "$(dirname "${BASH_SOURCE[0]}")/example.sh" ucs 2.5e-3 "$@"
