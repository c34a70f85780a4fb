#!/usr/bin/env bash
# Build the FMU's shared library in release and pack both FMUs:
#   target/fmu/FdemSpecimen.fmu       (FMI 2.0, binaries/linux64/FdemSpecimen.so)
#   target/fmu/FdemSpecimen-fmi3.fmu  (FMI 3.0, binaries/x86_64-linux/FdemSpecimen.so)
# with the shipped cases in resources/ and documentation/index.html.
set -euo pipefail
# shellcheck source=scripts/common.sh
. "$(dirname "${BASH_SOURCE[0]}")/common.sh"
ensure_all
cargo build --release -p fdem-fmu
"$VENV/bin/python" scripts/pack_fmu.py target/release/libfdem_fmu.so \
    target/release/fdem-fmu-describe target/fmu
