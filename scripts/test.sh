#!/usr/bin/env bash
# The whole test suite on a fresh machine: installs the package (release build) with its test
# extras, then runs the Rust tests and the Python tests.
set -euo pipefail
cd "$(dirname "$0")/.."
python3 -m pip install --quiet --upgrade "pip>=23" 
python3 -m pip install --quiet -e ".[test]"
cargo test --release
python3 -m pytest -q
