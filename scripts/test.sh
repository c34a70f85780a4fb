#!/usr/bin/env bash
# The tests: formatting, lints, release build, the test suite (release mode), bench build.
# Sets up what it needs on a fresh machine; exits non-zero when anything fails.
set -euo pipefail
# shellcheck source=scripts/common.sh
. "$(dirname "${BASH_SOURCE[0]}")/common.sh"
ensure_all

echo "== cargo fmt --all --check"
cargo fmt --all --check
echo "== cargo clippy --workspace --all-targets -- -D warnings"
cargo clippy --workspace --all-targets -- -D warnings
echo "== cargo build --release"
cargo build --release
if has_nextest; then
    echo "== cargo nextest run --workspace --release"
    cargo nextest run --workspace --release
else
    echo "== cargo test --workspace --release"
    cargo test --workspace --release
fi
echo "== cargo bench --no-run"
cargo bench --no-run
echo "== all tests passed"
