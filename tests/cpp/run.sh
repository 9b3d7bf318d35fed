#!/usr/bin/env bash
# The C ABI's C and C++ tests: builds the library (cargo build --release, honouring
# CARGO_TARGET_DIR), builds the tests and examples with make, and runs
#   - the C++17 tests against Debian's Eigen, with the Rust run's metrics as reference,
#   - the spatial C++17 test: the 7-joint arm of `fbrms defaults --scenario spatial7`,
#   - the C99 test, and both under valgrind (no error, no leak),
#   - the C and C++ examples (the spatial one on spatial7), the install into a temporary prefix with pkg-config,
#   - the FMU dlopen example when `fbrms fmu` can build the FMU.
# Installs what it needs (Eigen, valgrind, pkg-config, make, g++) when missing, as root on
# Debian. Exits non-zero on any failure; the last line is "N passed, N failed".
# `run.sh --bench` also runs the C++ bench.
set -uo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
TARGET_DIR="${CARGO_TARGET_DIR:-$ROOT/target}"
LIB_DIR="$TARGET_DIR/release"
BUILD="$HERE/build"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT

passed=0
failed=0
# shellcheck source=../checks.sh
. "$HERE/../checks.sh"

# --- tools
missing=()
command -v make >/dev/null || missing+=(make)
command -v g++ >/dev/null || missing+=(g++)
command -v pkg-config >/dev/null || missing+=(pkg-config)
command -v valgrind >/dev/null || missing+=(valgrind)
command -v readelf >/dev/null || missing+=(binutils)
command -v unzip >/dev/null || missing+=(unzip)
[ -f /usr/include/eigen3/Eigen/Dense ] || missing+=(libeigen3-dev)
install_missing "${missing[@]}"

# --- the library, the CLI (for install and fmu) and the Rust reference run
cd "$ROOT" || exit 1
if ! cargo build --release || ! cargo build --release --example capi_reference; then
    echo "cargo build failed"
    failed=$((failed + 1))
    finish
fi
REF_FULL="$WORK/reference_100s.txt"
REF_SHORT="$WORK/reference_0.5s.txt"
step "Rust reference metrics (pure Rust core, 100 s and 0.5 s)" \
    bash -c "'$TARGET_DIR/release/examples/capi_reference' 100 > '$REF_FULL' && '$TARGET_DIR/release/examples/capi_reference' 0.5 > '$REF_SHORT'"

# The spatial test's model: the `system` of the spatial7 run file the CLI prints.
SPATIAL_SYSTEM="$WORK/spatial7_system.json"
SPATIAL_REF_FULL="$WORK/reference_spatial7_5s.txt"
SPATIAL_REF_SHORT="$WORK/reference_spatial7_0.2s.txt"
spatial_inputs() {
    "$TARGET_DIR/release/fbrms" defaults --scenario spatial7 | python3 -c 'import json, sys; json.dump(json.load(sys.stdin)["system"], sys.stdout)' > "$SPATIAL_SYSTEM" || return 1
    "$TARGET_DIR/release/examples/capi_reference" 5 spatial7 > "$SPATIAL_REF_FULL" && "$TARGET_DIR/release/examples/capi_reference" 0.2 spatial7 > "$SPATIAL_REF_SHORT"
}
step "spatial7's system (fbrms defaults --scenario spatial7) and its Rust reference metrics (5 s and 0.2 s)" spatial_inputs

step "build C/C++ tests, examples, bench (make)" make -s -C "$HERE" FBRMS_LIB_DIR="$LIB_DIR" BUILD="$BUILD" all || finish

# The tests record the versioned SONAME and load it through the Makefile's link to the build.
soname_test() {
    local soname
    soname=$(readelf -d "$LIB_DIR/libfbrms.so" | sed -n 's/.*Library soname: \[\(.*\)\]/\1/p')
    [ "$soname" = "libfbrms.so.$(sed -n 's/^#define FBRMS_ABI_VERSION \([0-9]*\)$/\1/p' "$ROOT/include/fbrms.h")" ] || { echo "SONAME $soname"; return 1; }
    for program in test_c test_capi test_spatial example_c; do
        grep -q "(NEEDED).*\[$soname\]" <<<"$(readelf -d "$BUILD/$program")" || { echo "$program does not record $soname"; return 1; }
        grep -q "$soname => $BUILD/lib/$soname" <<<"$(ldd "$BUILD/$program")" || { ldd "$BUILD/$program"; return 1; }
    done
    echo "the tests record $soname"
}
step "C/C++ tests linked against the SONAME libfbrms.so.FBRMS_ABI_VERSION" soname_test

VALGRIND=(valgrind -q --error-exitcode=1 --leak-check=full --errors-for-leak-kinds=definite,indirect)
step "C++ tests (Eigen), closed loop vs Rust over 100 s" "$BUILD/test_capi" "$REF_FULL"
step "C++ spatial test (Eigen): spatial7 vs Rust over 5 s, error dynamics, mount" "$BUILD/test_spatial" "$SPATIAL_SYSTEM" "$SPATIAL_REF_FULL"
step "C99 test" "$BUILD/test_c"
step "C99 test under valgrind" "${VALGRIND[@]}" "$BUILD/test_c"
step "C++ tests under valgrind (closed loop over 0.5 s)" "${VALGRIND[@]}" "$BUILD/test_capi" "$REF_SHORT"
step "C++ spatial test under valgrind (closed loop over 0.2 s)" "${VALGRIND[@]}" "$BUILD/test_spatial" "$SPATIAL_SYSTEM" "$SPATIAL_REF_SHORT"

check_example_output() { # the four laws' lines, with the scenario's RMS errors (mm)
    local out
    out="$("$@")" || return 1
    echo "$out"
    for law in NONE MBDF BEDP LQR; do
        grep -q "^$law " <<<"$out" || { echo "no line for $law"; return 1; }
    done
}
step "C example: scenario through the ABI (100 s)" check_example_output "$BUILD/example_c" 100
step "C++ example: scenario with Eigen::Map (10 s)" check_example_output "$BUILD/example_cpp" 10

# The spatial C++ example (its own checks: the worksite on the deck's Isometry3d, the tip, the
# tracking bound on the deck), and its ground runs against the Rust core's spatial7 figures
# over the same 5 s, to the 9 decimals of a millimetre it prints.
check_spatial_example() {
    local out
    out="$("$BUILD/example_spatial_deck" "$SPATIAL_SYSTEM" 5)" || { echo "$out"; return 1; }
    echo "$out"
    printf '%s\n' "$out" > "$WORK/spatial_example.txt"
    python3 - "$SPATIAL_REF_FULL" "$WORK/spatial_example.txt" <<'PY'
import re, sys
ref = {}
for line in open(sys.argv[1]):
    law, key, value = line.split()
    ref[(law, key)] = float(value)
seen = 0
for line in open(sys.argv[2]):
    m = re.match(r"(\w+)\s+ground: rms ([0-9.]+) mm, max ([0-9.]+) mm", line)
    if m:
        law = m.group(1).lower()
        for key, printed in (("rms_error", m.group(2)), ("max_error", m.group(3))):
            if abs(float(printed) - ref[(law, key)] * 1e3) > 1e-9:
                sys.exit(f"{law} {key}: the example printed {printed} mm, the Rust core gives {ref[(law, key)] * 1e3:.9f} mm")
        seen += 1
if seen != 5:
    sys.exit(f"{seen} laws' ground lines, expected 5")
print("the ground runs equal the Rust core's spatial7 figures (5 laws)")
PY
}
step "C++ example: spatial7 on a rolling deck, Eigen::Isometry3d mount, Eigen::Map (5 s)" check_spatial_example

install_test() {
    local prefix="$WORK/prefix"
    "$TARGET_DIR/release/fbrms" install --prefix "$prefix" || return 1
    local soname
    soname=$(readelf -d "$LIB_DIR/libfbrms.so" | sed -n 's/.*Library soname: \[\(.*\)\]/\1/p')
    for f in "lib/$soname" lib/libfbrms.so lib/libfbrms.a include/fbrms.h lib/pkgconfig/fbrms.pc; do
        [ -f "$prefix/$f" ] || { echo "missing $f"; return 1; }
    done
    [ "$(readlink "$prefix/lib/libfbrms.so")" = "$soname" ] || { echo "lib/libfbrms.so is not a link to $soname"; return 1; }
    cmp -s "$prefix/include/fbrms.h" "$ROOT/include/fbrms.h" || { echo "installed header differs"; return 1; }
    export PKG_CONFIG_PATH="$prefix/lib/pkgconfig"
    [ "$(pkg-config --modversion fbrms)" = "$(sed -n 's/^version = "\(.*\)"/\1/p' "$ROOT/Cargo.toml" | head -1)" ] || { echo "pkg-config version"; return 1; }
    # Shared: found at run time through the rpath, from the prefix (not the build tree).
    cc "$ROOT/examples/c/scenario.c" $(pkg-config --cflags --libs fbrms) -o "$WORK/app_shared" || return 1
    # (grep on a here-string: `ldd | grep -q` fails under pipefail when grep exits first)
    grep -q "$soname => $prefix/lib/$soname" <<<"$(ldd "$WORK/app_shared")" || { ldd "$WORK/app_shared"; echo "not linked to the installed $soname"; return 1; }
    "$WORK/app_shared" 1 || return 1
    # Static: the archive and the system libraries it needs.
    cc "$ROOT/examples/c/scenario.c" $(pkg-config --cflags fbrms) "$prefix/lib/libfbrms.a" $(pkg-config --static --libs-only-other --libs-only-l fbrms | sed 's/-lfbrms//') -o "$WORK/app_static" || return 1
    ! grep -q libfbrms <<<"$(ldd "$WORK/app_static")" || { echo "static build still needs libfbrms.so"; return 1; }
    "$WORK/app_static" 1
}
step "install into a prefix, build with pkg-config (shared and static)" install_test

fmu_test() {
    local out="$WORK/fmu"
    if ! "$TARGET_DIR/release/fbrms" fmu --out "$out"; then
        echo "fbrms fmu could not build the FMU"
        return 1
    fi
    mkdir -p "$out/unpacked" && (cd "$out/unpacked" && unzip -q ../FBRMS.fmu) || return 1
    "$BUILD/fmu_dlopen" "$out/unpacked"
}
step "FMU binary loaded with dlopen and stepped through fmi2 functions" fmu_test

if [ "${1:-}" = "--bench" ]; then
    step "C++ bench" "$BUILD/bench_capi"
fi
finish
