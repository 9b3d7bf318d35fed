#!/usr/bin/env bash
# Builds the FMUs (the default arm; the 4-link arm of examples/params/four_links.json; the
# spatial7 arm; the default arm, spatial7 and planar6 with the law none) and runs the fmpy
# and libcosim tests in a virtual environment at the repo root.
# Honours CARGO_TARGET_DIR. Extra arguments go to pytest.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$root"
# The packages of requirements.txt, installed into a new .venv and again into an existing
# one whenever the file changes (its copy in the .venv is the stamp of the last install).
requirements=tests/python/requirements.txt
stamp=.venv/fbrms-requirements.txt
if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
fi
if ! cmp -s "$requirements" "$stamp"; then
    .venv/bin/pip install --quiet -r "$requirements"
    cp "$requirements" "$stamp"
fi
# The cdylib is not rebuilt by `cargo run`, so build the library explicitly first.
cargo build --release --lib --quiet
cargo run --release --quiet -- fmu --out out/fmu
cargo run --release --quiet -- fmu --params examples/params/four_links.json --out out/fmu4
# The spatial arm's FMUs, the 6-DoF station module among them.
cargo run --release --quiet -- fmu --scenario spatial7 --out out/fmu-spatial7
# The station example's NONE run: libcosim cannot set the law's enumeration, so it is built in.
cargo run --release --quiet -- fmu --law none --out out/fmu-none
# The 3-D example's NONE run, and planar6's (the planar arm on the 6-DoF base) that checks the
# 3-D station path against the planar one in the plane.
cargo run --release --quiet -- fmu --scenario spatial7 --law none --out out/fmu-spatial7-none
cargo run --release --quiet -- fmu --scenario planar6 --law none --out out/fmu-planar6-none
# Native metrics are computed fresh for every test run, so they always match this build.
rm -rf out/fmu-native
exec .venv/bin/python -m pytest tests/python "$@"
