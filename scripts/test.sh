#!/usr/bin/env bash
# The whole test suite on a fresh machine: checks the crate's formatting and lints, installs
# the package (release build) with its test extras, then runs the Rust tests and the Python tests.
set -euo pipefail
cd "$(dirname "$0")/.."
# Formatting and lints, where the toolchain has rustfmt and clippy (rustup's default profile does).
if cargo fmt --version >/dev/null 2>&1; then cargo fmt --check; else echo "rustfmt not installed: formatting not checked"; fi
if cargo clippy --version >/dev/null 2>&1; then
    cargo clippy --quiet --release --all-targets --features python -- -D warnings
else
    echo "clippy not installed: lints not checked"
fi
python3 -m pip install --quiet --upgrade "pip>=23"
python3 -m pip install --quiet -e ".[test]"
cargo test --release
python3 -m pytest -q
