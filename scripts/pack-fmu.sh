#!/usr/bin/env bash
# Build the workspace in release (the FMU's shared library with it) and pack both FMUs:
#   target/fmu/FdemSpecimen.fmu       (FMI 2.0, binaries/linux64/FdemSpecimen.so)
#   target/fmu/FdemSpecimen-fmi3.fmu  (FMI 3.0, binaries/x86_64-linux/FdemSpecimen.so)
# with the shipped cases in resources/ and documentation/index.html, and the servo frame:
#   target/fmu/ServoFrame.fmu         (FMI 2.0, pythonfmu: fmu/servo_frame/servo_frame.py)
# `target` is $CARGO_TARGET_DIR where that is set (the library, the describe tool and the
# FMUs all live under it). With --no-servo-frame (scripts/main.sh) the servo frame is left
# out, and with it pythonfmu (the analysis package's extra cosim).
set -euo pipefail
# shellcheck source=scripts/common.sh
. "$(dirname "${BASH_SOURCE[0]}")/common.sh"
SERVO_FRAME=1
if [ "${1:-}" = --no-servo-frame ]; then
    SERVO_FRAME=
fi
# pack_fmu.py is standard library only; fmpy drives the FMUs (analysis/examples), and the
# servo frame needs pythonfmu
ensure_all "fmu${SERVO_FRAME:+,cosim}"
"${CARGO_BUILD[@]}"
TARGET=${CARGO_TARGET_DIR:-target}
"$VENV/bin/python" scripts/pack_fmu.py "$TARGET/release/libfdem_fmu.so" \
    "$TARGET/release/fdem-fmu-describe" "$TARGET/fmu"
if [ -n "$SERVO_FRAME" ]; then
    pack_servo_frame "$TARGET/fmu"
fi
