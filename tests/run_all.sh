#!/usr/bin/env bash
# Every test of the project, on a fresh Debian machine as well as on a developer's:
#   1. Rust: unit, integration and doc tests (release mode: the scenario runs are long);
#      benches are compiled so that they cannot rot.
#   2. The FMUs through fmpy and libcosim (pytest in a virtual environment .venv at the repo root).
#   3. The C ABI from C99 and C++17 against Debian's Eigen, also under valgrind.
#   4. The C ABI policy: SONAME, a program built against an old header, abidiff against
#      the committed baseline (Debian's abigail-tools).
# Each part installs what it needs. Exit status is non-zero when any part fails.
set -uo pipefail
cd "$(dirname "$0")/.."

failed=()
run_part() {
    local name=$1
    shift
    echo "==> $name"
    if "$@"; then
        echo "==> $name: ok"
    else
        echo "==> $name: FAILED"
        failed+=("$name")
    fi
}

run_part "rust tests" cargo test --release
run_part "benches compile" cargo bench --no-run
run_part "fmu (fmpy, libcosim)" bash tests/python/run.sh
run_part "c and c++ (eigen, valgrind)" bash tests/cpp/run.sh
run_part "c abi policy (abidiff, old header)" bash tests/abi/run.sh

if [ ${#failed[@]} -ne 0 ]; then
    echo "failed parts: ${failed[*]}"
    exit 1
fi
echo "all test parts passed"
