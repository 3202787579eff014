#!/usr/bin/env bash
# The whole test suite on a fresh machine: checks the crate's formatting and lints, installs
# the package (release build) with its test extras, then runs the Rust tests and the Python tests.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo fmt --check
cargo clippy --quiet --release --all-targets --features python -- -D warnings
python3 -m pip install --quiet --upgrade "pip>=23"
python3 -m pip install --quiet -e ".[test]"
cargo test --release
python3 -m pytest -q
