#!/usr/bin/env bash
# The main job: build in release and run the uniaxial compression case at 2.5 mm,
# writing out/ucs/series.csv and out/ucs/summary.json and printing the summary.
# Extra arguments go to `fdem run` (e.g. --threads 4).
set -euo pipefail
# shellcheck source=scripts/common.sh
. "$(dirname "${BASH_SOURCE[0]}")/common.sh"
ensure_all

cargo build --release --bin fdem
cargo run --release --quiet --bin fdem -- \
    run cases/ucs.toml --element-size 2.5e-3 --out out/ucs "$@"
