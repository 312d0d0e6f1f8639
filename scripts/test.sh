#!/usr/bin/env bash
# Every test of the project: Rust (whole workspace, release) and Python (the frw wheel is
# built from crates/frw-py into .venv, then mypy --strict and pytest run against it).
# This is the README's test command, and .ci/run calls it.
set -euo pipefail
cd "$(dirname "$0")/.."
log=$(mktemp)
trap 'rm -f "$log"' EXIT

echo "== Rust: cargo test (release)"
cargo build --release --workspace --exclude frw-py
cargo test --release --workspace --exclude frw-py 2>&1 | tee "$log"

echo "== Python: .venv with requirements-dev.txt and the frw wheel"
[ -x .venv/bin/python ] || python3 -m venv .venv
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet -r requirements-dev.txt
.venv/bin/python -m pip install --quiet --force-reinstall --no-deps ./crates/frw-py

echo "== Python: mypy --strict"
.venv/bin/python -m mypy --strict crates/frw-py/python/frw tests/python examples benches

echo "== Python: pytest"
FRW_BIN="$PWD/target/release/frw" .venv/bin/python -m pytest tests/python -q 2>&1 | tee -a "$log"

echo "== Fuzz: each reader briefly on its corpus (FRW_FUZZ_SECONDS, default 15; 0 skips)"
if [ "${FRW_FUZZ_SECONDS:-15}" != 0 ]; then
  bash scripts/fuzz.sh "${FRW_FUZZ_SECONDS:-15}"
fi

# One closing line over both runners (cargo's last line is often a crate with no doc tests).
awk '/^test result:/ { for (i = 1; i <= NF; i++) { if ($i == "passed;") p += $(i-1); if ($i == "failed;") f += $(i-1) } }
     /^[0-9]+ passed/ { p += $1; for (i = 1; i <= NF; i++) if ($i ~ /^failed/) f += $(i-1) }
     END { printf "frw: %d passed, %d failed\n", p, f }' "$log"
