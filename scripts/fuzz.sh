#!/usr/bin/env bash
# Fuzz frw's readers with libFuzzer (cargo-fuzz, nightly toolchain).
#   scripts/fuzz.sh [SECONDS_PER_TARGET] [TARGET...]
# CI runs each target briefly on its committed corpus (fuzz/corpus/TARGET), writing new
# inputs to a scratch directory. The scheduled run (FRW_FUZZ_GROW=1 scripts/fuzz.sh 600)
# adds them to the corpus; minimise it afterwards with `cargo +nightly fuzz cmin TARGET`.
# A crash is written to fuzz/artifacts/TARGET/ and fails the script: turn it into a test in
# crates/frw-io/tests/fuzz_regressions.rs.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-20}"
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(scenario_toml csv_table mcap_log measurement_toml course_csv logger_csv)
command -v cargo-fuzz >/dev/null 2>&1 || cargo install cargo-fuzz --locked --version 0.13.2
rustup toolchain list | grep -q nightly || { echo "fuzz: a nightly toolchain is needed (rustup toolchain install nightly)"; exit 1; }
cd fuzz
for t in "${targets[@]}"; do
  echo "== fuzz $t for ${seconds}s"
  if [ "${FRW_FUZZ_GROW:-0}" = 1 ]; then dirs=("corpus/$t"); else scratch=$(mktemp -d); dirs=("$scratch" "corpus/$t"); fi
  cargo +nightly fuzz run "$t" "${dirs[@]}" -- -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 2>&1 \
    | grep -E "^(#[0-9]+.*(DONE|INITED)|stat::number_of_executed_units|stat::peak_rss_mb|.*(ERROR|panicked|SUMMARY).*)" || true
  found=$(find "artifacts/$t" -type f \( -name 'crash-*' -o -name 'oom-*' -o -name 'timeout-*' -o -name 'leak-*' \) 2>/dev/null | head -n 5)
  if [ -n "$found" ]; then
    echo "fuzz: $t found a failure: $found"; exit 1
  fi
done
echo "fuzz: no crashes"
