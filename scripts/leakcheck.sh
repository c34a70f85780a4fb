#!/usr/bin/env bash
# Instantiate / step / state / free cycles of the packed FMU's library under valgrind:
#   scripts/leakcheck.sh [CYCLES]      (default 300; needs scripts/pack-fmu.sh first)
# Installs valgrind with apt-get when missing. Prints valgrind's leak summary; exits
# non-zero when valgrind finds a definite leak or a memory error.
set -euo pipefail
# shellcheck source=scripts/common.sh
. "$(dirname "${BASH_SOURCE[0]}")/common.sh"
ensure_packages valgrind build-essential
cycles=${1:-300}
fmu=target/fmu/FdemSpecimen.fmu
[ -f "$fmu" ] || { echo "error: no $fmu: run scripts/pack-fmu.sh" >&2; exit 2; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$VENV/bin/python" -c "import zipfile, sys; zipfile.ZipFile(sys.argv[1]).extractall(sys.argv[2])" "$fmu" "$work/fmu"
cc -O1 -g -Wall -o "$work/fmu_cycles" scripts/fmu_cycles.c -ldl
valgrind --leak-check=full --show-leak-kinds=definite,indirect --errors-for-leak-kinds=definite \
    --error-exitcode=3 --num-callers=30 \
    "$work/fmu_cycles" "$work/fmu/binaries/linux64/FdemSpecimen.so" "$work/fmu/resources" \
    "$cycles" "$work/out"
echo "leak check: $cycles cycles, no definite leak and no memory error"
