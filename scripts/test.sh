#!/usr/bin/env bash
# Every test of the project: Rust (whole workspace, release) and Python (the frw wheel is
# built from crates/frw-py into .venv, then mypy --strict and pytest run against it).
# This is the README's test command, and .ci/run calls it.
set -euo pipefail
cd "$(dirname "$0")/.."
log=$(mktemp)
trap 'rm -f "$log"' EXIT
# each phase's wall time, printed as it ends and summed up at the close
phase_start=$SECONDS
phases=""
took() { phases="$phases$1 $((SECONDS - phase_start)) s; "; echo "   ($1 took $((SECONDS - phase_start)) s)"; phase_start=$SECONDS; }

# The Python packages install in the background while cargo builds (pip waits on the
# network and the disk more than on the CPU).
[ -x .venv/bin/python ] || python3 -m venv .venv
( .venv/bin/python -m pip install --quiet --upgrade pip && .venv/bin/python -m pip install --quiet -r requirements-dev.txt ) > .venv/pip.log 2>&1 &
pip_job=$!

echo "== Rust: cargo test --no-run (release)"
# one build: `cargo test` builds the frw binary the CLI tests and pytest run (a separate
# `cargo build` first compiled frw-core, frw-io and frw-cli twice, 5 min on 2 cores, as
# the test build unifies the dev-dependencies' features). frw-py is in it (it has no Rust
# tests) so that its dependencies' features are unified with the rest, and the wheel's
# build below reuses every library; the criterion benchmarks (frw-bench) are not.
cargo test --release --workspace --exclude frw-bench --no-run 2>&1 | sed "/^  Executable/d" || { echo "the Rust build failed"; exit 1; }
took "Rust build"

echo "== Python: .venv with requirements-dev.txt; the frw wheel (abi3, CPython >= 3.10) and sdist"
wait "$pip_job" || { cat .venv/pip.log; echo "pip could not install requirements-dev.txt"; exit 1; }
rm -rf target/wheels
.venv/bin/maturin build --release -m crates/frw-py/Cargo.toml --out target/wheels 2>&1 | tail -1
.venv/bin/maturin sdist -m crates/frw-py/Cargo.toml --out target/wheels 2>&1 | tail -1
wheel=$(ls target/wheels/frw-*-abi3-*.whl)
ls target/wheels/frw-*.tar.gz >/dev/null
.venv/bin/python -m pip install --quiet --force-reinstall --no-deps "$wheel"
took "wheel and sdist"

# The Python phases run beside the Rust tests: those keep both cores busy only in part
# (one test binary at a time, each ending on its slowest test), and the fresh venv and
# mypy mostly wait on the disk or use one core.
python_phases() {
  phase_start=$SECONDS
  echo "== Python: the wheel in a fresh venv without a Rust toolchain, on the oldest Python here"
  oldest=""
  for cand in python3.10 "$(pyenv root 2>/dev/null)"/versions/3.10*/bin/python3.10; do
    if "$cand" -c "import sys; assert sys.version_info[:2] == (3, 10)" 2>/dev/null; then oldest=$cand; break; fi
  done
  if [ -z "$oldest" ]; then oldest=python3; echo "no Python 3.10 here: the fresh venv runs $(python3 --version)"; fi
  fresh=$(mktemp -d)
  "$oldest" -m venv "$fresh/venv"
  "$fresh/venv/bin/python" -m pip install --quiet "$wheel" matplotlib
  (
    cd "$fresh"
    PATH="$fresh/venv/bin:/usr/bin:/bin"
    python -c "import sys, frw; print('frw', frw.__version__ if hasattr(frw, '__version__') else '', 'on Python', sys.version.split()[0])"
    python "$OLDPWD/examples/fig7.py" "$fresh/fig7.png"
    python -c "import frw, sys; m = frw.Measurement.load(sys.argv[1]); print('measurement description read:', sorted(m.spec))" "$OLDPWD/configs/measurement_example.toml"
    if command -v cargo >/dev/null; then echo "cargo is on the fresh venv's PATH: the wheel test proves nothing"; exit 1; fi
  )
  rm -rf "$fresh"
  took "fresh venv"

  echo "== Python: mypy --strict"
  .venv/bin/python -m mypy --strict crates/frw-py/python/frw tests/python examples benches
  took "mypy"

  echo "== Python: pytest"
  FRW_BIN="$PWD/target/release/frw" .venv/bin/python -m pytest tests/python -q 2>&1
  took "pytest"
}
pylog=$(mktemp)
trap 'rm -f "$log" "$pylog"; [ -n "${py_job:-}" ] && kill "$py_job" 2>/dev/null; true' EXIT
( set -euo pipefail; python_phases ) > "$pylog" 2>&1 &
py_job=$!

echo "== Rust: cargo test (release), the Python phases beside it (shown when it ends)"
rust_rc=0
cargo test --release --workspace --exclude frw-bench 2>&1 | tee "$log" || rust_rc=$?
took "cargo test"
py_rc=0
wait "$py_job" || py_rc=$?
py_job=""
took "the Python phases' remainder"
cat "$pylog"
cat "$pylog" >> "$log"
if [ "$rust_rc" != 0 ] || [ "$py_rc" != 0 ]; then
  echo "frw: the Rust tests exited $rust_rc, the Python phases $py_rc"
  exit 1
fi

# Every committed corpus input is replayed through its target's check by `cargo test`
# (crates/frw-io/tests/fuzz_corpora.rs). Fuzzing proper (a nightly toolchain, libFuzzer)
# runs when asked: FRW_FUZZ_SECONDS=15 bash scripts/test.sh fuzzes each reader for 15 s.
if [ "${FRW_FUZZ_SECONDS:-0}" != 0 ]; then
  echo "== Fuzz: each reader for ${FRW_FUZZ_SECONDS} s on its corpus"
  bash scripts/fuzz.sh "${FRW_FUZZ_SECONDS}"
  took "fuzz"
fi
echo "phases: $phases"

# One closing line over both runners (cargo's last line is often a crate with no doc tests).
awk '/^test result:/ { for (i = 1; i <= NF; i++) { if ($i == "passed;") p += $(i-1); if ($i == "failed;") f += $(i-1) } }
     /^[0-9]+ passed/ { p += $1; for (i = 1; i <= NF; i++) if ($i ~ /^failed/) f += $(i-1) }
     END { printf "frw: %d passed, %d failed\n", p, f }' "$log"
