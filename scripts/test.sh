#!/usr/bin/env bash
# The project's test command (README): format, lints, then every test in the workspace.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo fmt --all -- --check
# --release: the lint pass then shares the build scripts and proc macros (serde_derive,
# clap_derive, thiserror-impl, ...) with the release build below instead of compiling
# them a second time in the dev profile.
cargo clippy --release --workspace --all-targets -- -D warnings
cargo build --release --bin hapticnet
cargo test --workspace --release
