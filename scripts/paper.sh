#!/usr/bin/env bash
# The seed paper's whole study in one command: the Brazilian and UCS calibration runs and
# both flaw sweeps (cases/sweeps/single_flaw.toml, double_flaw.toml) at element size H,
# run on a dask.distributed LocalCluster (one fdem run per core), then the paper's figures
# and REPORT.md, which sets our numbers beside the seed's (fdem_analysis.studies.paper).
#
#   scripts/paper.sh [H] [paper options]
#
# H [m] defaults to 1.25e-3, a quicker look (67 min on 2 cores of a fast machine). The
# seed's 1e-3 made docs/paper: its 15 runs took 689 min on one core each on a slower
# 2-core machine, so at most about 6 h there. Output: out/paper-H/ (REPORT.md,
# figures/, the run folders); FDEM_PAPER_OUT overrides it. Finished runs are not run
# again and half-done ones resume from their checkpoints (every 5 minutes of a run, and
# at a stop signal: docs/checkpoints.md), so a killed study started again loses at most
# a few minutes a run and finishes only the rest. Extra options go to
# `python -m fdem_analysis paper`, e.g. --workers N, --scheduler tcp://host:8786,
# --threads-per-run T, --notes docs/paper/NOTES.md --publish docs/paper (how
# docs/paper/ was made), --realisations N (every configuration, the calibration too, on
# the meshes mesh.seed = 1..N: means, 95 % intervals and statistical verdicts; N times
# the runs; docs/sweeps.md).
set -euo pipefail
# shellcheck source=scripts/common.sh
. "$(dirname "${BASH_SOURCE[0]}")/common.sh"
H=1.25e-3
if [ $# -gt 0 ] && [[ $1 != -* ]]; then
    H=$1
    shift
fi
ensure_all
echo "== ${CARGO_BUILD[*]}"
"${CARGO_BUILD[@]}"
OUT=${FDEM_PAPER_OUT:-out/paper-$H}
echo "== python -m fdem_analysis paper -o $OUT --element-size $H $*"
FDEM_BIN="$PWD/target/release/fdem" \
    "$VENV/bin/python" -m fdem_analysis paper -o "$OUT" --element-size "$H" "$@"
