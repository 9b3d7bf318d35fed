#!/usr/bin/env bash
# Builds the FMUs (the default arm, and the 4-link arm of examples/params/four_links.json)
# and runs the fmpy tests in a virtual environment at the repo root.
# Honours CARGO_TARGET_DIR. Extra arguments go to pytest.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$root"
if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
    .venv/bin/pip install --quiet "fmpy>=0.3,<0.4" pytest numpy matplotlib
fi
# The cdylib is not rebuilt by `cargo run`, so build the library explicitly first.
cargo build --release --lib --quiet
cargo run --release --quiet -- fmu --out out/fmu
cargo run --release --quiet -- fmu --params examples/params/four_links.json --out out/fmu4
# Native metrics are computed fresh for every test run, so they always match this build.
rm -rf out/fmu-native
exec .venv/bin/python -m pytest tests/python "$@"
