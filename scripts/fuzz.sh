#!/usr/bin/env bash
# Short fuzz session over every cargo-fuzz target in fuzz/ (libFuzzer needs a nightly
# toolchain and cargo-fuzz). Without them, runs the same drivers as stable proptests.
#
#   scripts/fuzz.sh            # 30 s per target
#   FUZZ_SECONDS=300 scripts/fuzz.sh decode session_ops
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${FUZZ_SECONDS:-30}"
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(decode auth client_link session_ops)

if ! cargo +nightly --version >/dev/null 2>&1 || ! cargo fuzz --version >/dev/null 2>&1; then
    echo "fuzz.sh: no nightly toolchain or no cargo-fuzz (cargo install cargo-fuzz);" \
         "running the stable proptest drivers instead" >&2
    exec cargo test --release --test fuzz_drivers
fi

# Seed the decoder corpora with the golden vectors (when xxd is there).
command -v xxd >/dev/null || echo "fuzz.sh: no xxd, corpora start empty" >&2
for t in decode auth client_link; do
    command -v xxd >/dev/null || break
    mkdir -p "fuzz/corpus/$t"
    for f in protocol/tests/golden/*.hex; do
        xxd -r -p "$f" > "fuzz/corpus/$t/$(basename "$f" .hex)" 2>/dev/null || true
    done
done
for t in "${targets[@]}"; do
    echo "== fuzzing $t for ${secs}s"
    (cd fuzz && cargo +nightly fuzz run "$t" -- -max_total_time="$secs" -rss_limit_mb=2048)
done
