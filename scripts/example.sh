#!/usr/bin/env bash
# One coarse example run and its report:
#   scripts/example.sh CASE [ELEMENT_SIZE] [fdem run options...]
# runs cases/CASE.toml at ELEMENT_SIZE (default 2.5e-3 m) into out/CASE (series.csv,
# summary.json, result.nc), then writes the figures and summary.json of
# `python -m fdem_analysis report` into out/CASE/report.
set -euo pipefail
# shellcheck source=scripts/common.sh
. "$(dirname "${BASH_SOURCE[0]}")/common.sh"
ensure_all
ensure_venv

name=${1:?usage: scripts/example.sh CASE [ELEMENT_SIZE] [fdem run options...]}
shift
h=2.5e-3
if [ $# -gt 0 ] && [[ $1 != -* ]]; then
    h=$1
    shift
fi
case_file=cases/$name.toml
[ -f "$case_file" ] || { echo "error: no case file $case_file" >&2; exit 2; }

"${CARGO_BUILD[@]}"
./target/release/fdem run "$case_file" --element-size "$h" --out "out/$name" "$@"
"$VENV/bin/python" -m fdem_analysis report "out/$name/result.nc" -o "out/$name/report"
echo "result: out/$name/result.nc; figures: out/$name/report/"
