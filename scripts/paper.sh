#!/usr/bin/env bash
# The seed paper's whole study in one command: the Brazilian and UCS calibration runs and
# both flaw sweeps (cases/sweeps/single_flaw.toml, double_flaw.toml) at element size H,
# run on a dask.distributed LocalCluster (one fdem run per core), then the paper's figures
# and REPORT.md, which sets our numbers beside the seed's (fdem_analysis.studies.paper).
#
#   scripts/paper.sh [H] [paper options]
#   scripts/paper.sh --rebuild OUT [--digests DIR] [paper options]
#
# H [m] defaults to 1.25e-3, a quicker look (67 min on 2 cores of a fast machine). Output:
# the study folder $FDEM_STUDIES/paper-H (or paper-H-rN with --realisations N), outside
# the repository so that it outlasts a fresh clone: REPORT.md, figures/, the run folders.
# FDEM_STUDIES defaults to ${XDG_DATA_HOME:-~/.local/share}/fdem/studies; FDEM_PAPER_OUT
# names the folder itself. Finished runs are not run again and half-done ones resume from
# their checkpoints (every 5 minutes of a run, and at a stop signal: docs/checkpoints.md),
# so a killed study started again loses at most a few minutes a run and finishes only the
# rest. Each finished run leaves its digest (digest.npz, about 100 KB at 1 mm:
# docs/digests.md), which `python -m fdem_analysis digest STUDY --to DIR` gathers into a
# tree to commit. Extra options go to `python -m fdem_analysis paper`, e.g. --workers N,
# --scheduler tcp://host:8786, --threads-per-run T, --notes docs/paper/NOTES.md --publish
# docs/paper, --realisations N (every configuration, the calibration too, on the meshes
# mesh.seed = 1..N: means, 95 % intervals and statistical verdicts; N times the runs;
# docs/sweeps.md).
#
# --rebuild OUT runs no solver: it writes the report into OUT from the committed digests
# of a study (default docs/paper/ensemble-1mm/digests; its paper-args.txt holds the
# study's own options, e.g. --element-size 1e-3 --realisations 5), the same report the
# run folders gave; add --publish docs/paper/ensemble-1mm to replace the committed one.
set -euo pipefail
# shellcheck source=scripts/common.sh
. "$(dirname "${BASH_SOURCE[0]}")/common.sh"
if [ "${1:-}" = "--rebuild" ]; then
    [ $# -ge 2 ] || { echo "usage: scripts/paper.sh --rebuild OUT [--digests DIR] [options]" >&2; exit 2; }
    OUT=$2
    shift 2
    DIGESTS=docs/paper/ensemble-1mm/digests
    if [ "${1:-}" = "--digests" ]; then
        [ $# -ge 2 ] || { echo "scripts/paper.sh: --digests needs a folder" >&2; exit 2; }
        DIGESTS=$2
        shift 2
    fi
    [ -d "$DIGESTS" ] || { echo "scripts/paper.sh: no digests at $DIGESTS" >&2; exit 2; }
    ARGS=()
    if [ -f "$DIGESTS/paper-args.txt" ]; then
        read -r -a ARGS < "$DIGESTS/paper-args.txt"
    fi
    ensure_all
    echo "== ${CARGO_BUILD[*]}"
    "${CARGO_BUILD[@]}"
    echo "== python -m fdem_analysis paper -o $OUT ${ARGS[*]} --rebuild $DIGESTS $*"
    FDEM_BIN="$PWD/target/release/fdem" \
        "$VENV/bin/python" -m fdem_analysis paper -o "$OUT" "${ARGS[@]}" \
        --rebuild "$DIGESTS" "$@"
    exit
fi
H=1.25e-3
if [ $# -gt 0 ] && [[ $1 != -* ]]; then
    H=$1
    shift
fi
SUFFIX=""
prev=""
for a in "$@"; do
    case "$a" in
        --realisations=*) SUFFIX="-r${a#--realisations=}" ;;
        *) [ "$prev" = "--realisations" ] && SUFFIX="-r$a" ;;
    esac
    prev=$a
done
ensure_all
echo "== ${CARGO_BUILD[*]}"
"${CARGO_BUILD[@]}"
STUDIES=${FDEM_STUDIES:-${XDG_DATA_HOME:-$HOME/.local/share}/fdem/studies}
OUT=${FDEM_PAPER_OUT:-$STUDIES/paper-$H$SUFFIX}
echo "== python -m fdem_analysis paper -o $OUT --element-size $H $*"
FDEM_BIN="$PWD/target/release/fdem" \
    "$VENV/bin/python" -m fdem_analysis paper -o "$OUT" --element-size "$H" "$@"
