#!/usr/bin/env bash
# Runs every test of the workspace, after installing what the tests need on a fresh
# machine: a Python virtual environment with the independent readers (pyarrow) under
# target/pyenv. Also checks formatting and lints. Usage: bash scripts/test.sh
set -euo pipefail
cd "$(dirname "$0")/.."

venv=target/pyenv
stamp="$venv/.requirements"
if [ ! -x "$venv/bin/python" ] || ! cmp -s tests/python/requirements.txt "$stamp"; then
  echo "== installing the Python readers used by the tests into $venv"
  mkdir -p target
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet --disable-pip-version-check -r tests/python/requirements.txt
  cp tests/python/requirements.txt "$stamp"
fi
export URBANSCAN_PYTHON="$PWD/$venv/bin/python"

echo "== cargo fmt --check"
cargo fmt --all -- --check

echo "== cargo clippy"
cargo clippy --workspace --all-targets --locked -- -D warnings

# The Python package (python/) into the venv, for tests/python_package.rs: the dev profile
# (no release LTO), whose workspace crates are built at the test profile's level
# (Cargo.toml), in target/debug beside `cargo test`'s artifacts, which it shares where the
# features agree. No `--strip`: it changes the profile of every crate, which would then
# all be built twice.
echo "== the Python package: maturin develop into $venv"
started=$SECONDS
VIRTUAL_ENV="$PWD/$venv" "$venv/bin/maturin" develop --locked --profile dev -m python/Cargo.toml
echo "== the Python package built in $((SECONDS - started)) s"

echo "== cargo test"
log=$(mktemp)
trap 'rm -f "$log"' EXIT
cargo test --workspace --locked 2>&1 | tee "$log"
# One closing line for the whole workspace (cargo prints one per test binary, the last
# often a doc-test binary with no tests).
awk '/^test result:/ { p += $4; f += $6 } END { printf "%d passed, %d failed\n", p, f }' "$log"
