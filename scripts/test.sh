#!/usr/bin/env bash
# The project's test command: lints, the Rust test suite in release mode, then the cross-checks
# against the Python peers (VTK, meshio, scikit-image, Triangle, TetGen) and the cohort workflow
# on Snakemake. It installs what they need into a local virtual environment (.venv) by itself.
# Then the Python bindings (python/): a wheel built by maturin from the same release artifacts,
# installed into .venv, and their pytest suite.
set -euo pipefail
cd "$(dirname "$0")/.."

echo "== lints"
cargo fmt --check
cargo clippy --release --all-targets -- -D warnings
RUSTDOCFLAGS="-D warnings" cargo doc --release --no-deps --quiet

echo "== cargo test --release"
cargo test --release

echo "== Python peers"
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
.venv/bin/python -m pip install --quiet --disable-pip-version-check -r scripts/requirements.txt

export VENTRACK="$PWD/target/release/ventrack"
status=0
for script in scripts/crosscheck_*.py; do
  [ -e "$script" ] || continue
  echo "== $script"
  if ! .venv/bin/python "$script"; then
    echo "FAILED: $script"
    status=1
  fi
done
# The cohort workflow end to end (Snakemake from requirements.txt) on the synthetic BIDS
# dataset in a temporary folder: names, volumes against the truth, reruns, a broken subject.
echo "== scripts/cohort_workflow.py"
start=$(date +%s)
# Every session's volume from the mesh within 3% of the truth, or the check fails.
if ! .venv/bin/python scripts/cohort_workflow.py; then
  echo "FAILED: scripts/cohort_workflow.py"
  status=1
fi
echo "cohort workflow in $(($(date +%s) - start)) s"
echo "== Python bindings"
wheels="$(mktemp -d)"
start=$(date +%s)
.venv/bin/maturin build --release --quiet --manifest-path python/Cargo.toml \
  --interpreter .venv/bin/python --out "$wheels"
.venv/bin/python -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps \
  "$wheels"/ventrack-*.whl
echo "wheel built and installed in $(($(date +%s) - start)) s"
rm -rf "$wheels"
# Linted after the wheel: maturin's environment differs from cargo's, and pyo3's build script
# reruns whenever it changes, so this order compiles pyo3 for the wheel once.
cargo fmt --check -p ventrack-python
cargo clippy --release -p ventrack-python --no-deps -- -D warnings
# pytest exits 5 when it collects no test: the bindings' tests must exist, so that fails too.
if ! .venv/bin/python -m pytest -q python/tests; then
  echo "FAILED: pytest python/tests"
  status=1
fi
exit $status
