#!/usr/bin/env bash
# The project's test command (README): format, lints, then every test in the workspace.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo fmt --all -- --check
cargo clippy --workspace --all-targets -- -D warnings
cargo build --release --bin hapticnet
cargo test --workspace --release
