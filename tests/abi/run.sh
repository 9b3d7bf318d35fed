#!/usr/bin/env bash
# The C ABI policy's checks (see "ABI policy" in the README's C section):
#   1. the library's SONAME is libfbrms.so.N with N = FBRMS_ABI_VERSION of the header, and a
#      program linked with -lfbrms records libfbrms.so.N;
#   2. programs built against earlier headers run correctly or are refused cleanly at the
#      call that takes an old struct: error status and message, nothing written into or
#      past its struct (canaries, and valgrind on heap blocks of the old size): one built
#      against the header of main before FbrmsGains grew (tests/abi/old_header/fbrms.h,
#      before the policy), and one built against ABI 1's (tests/abi/v1_header/fbrms.h, the
#      step to ABI 2, whose structs grew for spatial arms);
#   3. the exported ABI equals the committed baseline tests/abi/libfbrms.abi (check.sh);
#   4. check.sh fails on a deliberately grown struct: FbrmsGains grown by one field in a
#      patched copy of the sources, and a small fixture library (grown, function removed:
#      fail; function added, or grown with the SONAME raised and blessed: pass).
# Installs what it needs (abigail-tools, valgrind, gcc, binutils) when missing, as root on
# Debian. Exits non-zero on any failure; the last line is "N passed, N failed".
#
# After an intended ABI change: raise FBRMS_ABI_VERSION in src/capi/mod.rs, regenerate the
# header, then record the baseline with
#   tests/abi/run.sh --bless
set -uo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
TARGET_DIR="${CARGO_TARGET_DIR:-$ROOT/target}"
BASELINE="$HERE/libfbrms.abi"
SUPP="$HERE/opaque_handles.supp"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT

passed=0
failed=0
# shellcheck source=../checks.sh
. "$HERE/../checks.sh"

# --- tools
missing=()
command -v abidiff >/dev/null || missing+=(abigail-tools)
command -v valgrind >/dev/null || missing+=(valgrind)
command -v cc >/dev/null || missing+=(gcc)
command -v readelf >/dev/null || missing+=(binutils)
install_missing "${missing[@]}"

# --- the libraries: release (what programs run against) and the abi profile (the same
# exports and #[repr(C)] layouts, with the DWARF types abidw reads; see Cargo.toml)
cd "$ROOT" || exit 1
if ! cargo build --release --lib || ! cargo build --profile abi --lib; then
    echo "cargo build failed"
    failed=$((failed + 1))
    finish
fi
RELEASE_LIB="$TARGET_DIR/release/libfbrms.so"
ABI_LIB="$TARGET_DIR/abi/libfbrms.so"
ABI_VERSION=$(sed -n 's/^#define FBRMS_ABI_VERSION \([0-9][0-9]*\)$/\1/p' "$ROOT/include/fbrms.h")
SONAME="libfbrms.so.$ABI_VERSION"
soname_of() { readelf -d "$1" | sed -n 's/.*Library soname: \[\(.*\)\]/\1/p'; }

if [ "${1:-}" = "--bless" ]; then
    bash "$HERE/check.sh" --bless "$ABI_LIB" "$BASELINE" "$SUPP"
    exit $?
fi

# A directory where the loader finds libfbrms.so.N (cargo writes libfbrms.so only).
RUNTIME="$WORK/lib"
mkdir -p "$RUNTIME" && ln -s "$RELEASE_LIB" "$RUNTIME/$SONAME"

soname_test() {
    [ -n "$ABI_VERSION" ] || { echo "no FBRMS_ABI_VERSION in include/fbrms.h"; return 1; }
    for lib in "$RELEASE_LIB" "$ABI_LIB"; do
        [ "$(soname_of "$lib")" = "$SONAME" ] || { echo "$lib: SONAME $(soname_of "$lib"), expected $SONAME"; return 1; }
    done
    printf '#include "fbrms.h"\nint main(void) { return fbrms_abi_version() == FBRMS_ABI_VERSION ? 0 : 1; }\n' > "$WORK/abi_version.c"
    cc -std=c99 -Wall -Werror -I "$ROOT/include" "$WORK/abi_version.c" -L "$TARGET_DIR/release" -Wl,-rpath,"$RUNTIME" -lfbrms -o "$WORK/abi_version" || return 1
    grep -q "(NEEDED).*\[$SONAME\]" <<<"$(readelf -d "$WORK/abi_version")" || { readelf -d "$WORK/abi_version" | grep NEEDED; echo "the program does not record $SONAME"; return 1; }
    "$WORK/abi_version" || { echo "fbrms_abi_version() differs from the header's FBRMS_ABI_VERSION"; return 1; }
    echo "SONAME $SONAME, recorded by programs; fbrms_abi_version() = FBRMS_ABI_VERSION = $ABI_VERSION"
}
step "SONAME libfbrms.so.FBRMS_ABI_VERSION, recorded by a program linked with -lfbrms" soname_test

# The old program links by the name the old SONAME gave it, libfbrms.so: through the link an
# installation makes (lib/libfbrms.so -> libfbrms.so.N) it reaches today's library.
old_program_test() {
    cc -std=c99 -Wall -Wextra -Werror -g -I "$HERE/old_header" "$HERE/old_program.c" \
        -L "$TARGET_DIR/release" -Wl,-rpath,"$RUNTIME" -lfbrms -o "$WORK/old_program" || return 1
    "$WORK/old_program" || return 1
    valgrind -q --error-exitcode=1 --leak-check=full --errors-for-leak-kinds=definite,indirect --show-possibly-lost=no "$WORK/old_program" >/dev/null
}
step "a program built against the old header (c648b45) is refused cleanly, nothing written past its structs (canaries, valgrind)" old_program_test

# ABI 1 -> 2: a program built against ABI 1's header reaching today's library by the
# unversioned name (the loader would refuse it by libfbrms.so.1 before it ran).
v1_program_test() {
    cc -std=c99 -Wall -Wextra -Werror -g -I "$HERE/v1_header" "$HERE/v1_program.c" \
        -L "$TARGET_DIR/release" -Wl,-rpath,"$RUNTIME" -lfbrms -o "$WORK/v1_program" || return 1
    "$WORK/v1_program" || return 1
    valgrind -q --error-exitcode=1 --leak-check=full --errors-for-leak-kinds=definite,indirect --show-possibly-lost=no "$WORK/v1_program" >/dev/null
}
step "a program built against ABI 1's header (046b9b3) is refused cleanly at its first sized struct (canaries, valgrind)" v1_program_test

step "exported ABI = baseline tests/abi/libfbrms.abi (abidiff)" bash "$HERE/check.sh" "$ABI_LIB" "$BASELINE" "$SUPP"

# FbrmsGains grown by one field at its end, as COUPLED's five weights grew it, in a copy of
# the sources built into the same target directory (its dependencies are reused).
grown_library_test() {
    local copy="$WORK/grown"
    mkdir -p "$copy"
    cp -r "$ROOT/Cargo.toml" "$ROOT/Cargo.lock" "$ROOT/build.rs" "$ROOT/cbindgen.toml" "$ROOT/src" "$ROOT/include" "$ROOT/benches" "$ROOT/examples" "$copy/" || return 1
    local file="$copy/src/capi/controller.rs"
    sed -i -e 's/^    pub coupled_feedforward: f64,$/&\n    pub grown_by_the_abi_check: f64,/' \
        -e 's/^            coupled_feedforward: p.coupled_feedforward,$/&\n            grown_by_the_abi_check: 0.0,/' "$file"
    [ "$(grep -c grown_by_the_abi_check "$file")" -eq 2 ] || { echo "could not grow FbrmsGains in the copy of $file"; return 1; }
    (cd "$copy" && CARGO_TARGET_DIR="$TARGET_DIR" cargo build --profile abi --lib -q) || return 1
    cp "$TARGET_DIR/abi/libfbrms.so" "$WORK/libfbrms_grown.so"
    # A cdylib's file name has no hash: the copy wrote target/abi/deps/libfbrms.so, which
    # cargo would take for the real build's fresh output. Removed, it is linked again from
    # the real sources (seconds, incremental; the release build is not touched).
    rm -f "$TARGET_DIR/abi/deps/libfbrms.so" "$TARGET_DIR/abi/libfbrms.so"
    (cd "$ROOT" && cargo build --profile abi --lib -q) || return 1
    bash "$HERE/check.sh" "$ABI_LIB" "$BASELINE" "$SUPP" >/dev/null || { echo "the real library is not back in target/abi"; return 1; }
    local out
    out=$(bash "$HERE/check.sh" "$WORK/libfbrms_grown.so" "$BASELINE" "$SUPP")
    local status=$?
    echo "$out" | grep -E "FbrmsGains|size changed|abi check" | head -8
    [ "$status" -eq 1 ] && grep -q "type size changed from 1536 to 1600" <<<"$out" && grep -q "raise FBRMS_ABI_VERSION" <<<"$out"
}
step "check.sh fails on FbrmsGains grown by a field without the version bump (patched copy)" grown_library_test

# The decisions of check.sh on a small library, variant by variant.
fixture_test() {
    local f="$WORK/fixture"
    mkdir -p "$f"
    build() { cc -std=c99 -g -shared -fPIC "$HERE/fixture.c" -Wl,-soname,"$2" "${@:3}" -o "$f/$1.so"; }
    build v1 libfixture.so.1 || return 1
    build grown libfixture.so.1 -DGROWN || return 1
    build removed libfixture.so.1 -DREMOVED || return 1
    build added libfixture.so.1 -DADDED || return 1
    build grown_bumped libfixture.so.2 -DGROWN || return 1
    local base="$f/baseline.abi"
    bash "$HERE/check.sh" --bless "$f/v1.so" "$base" >/dev/null || return 1
    expect() { # expect STATUS PATTERN LIB: check.sh's exit status and a line of its verdict
        local out status
        out=$(bash "$HERE/check.sh" "$3" "$base")
        status=$?
        if [ "$status" -ne "$1" ] || ! grep -q "$2" <<<"$out"; then
            echo "$out"
            echo "$(basename "$3"): status $status, expected $1 and \"$2\""
            return 1
        fi
        echo "$(basename "$3"): $(tail -1 <<<"$out")"
    }
    expect 0 "has the baseline's ABI" "$f/v1.so" || return 1
    expect 1 "raise FBRMS_ABI_VERSION" "$f/grown.so" || return 1
    expect 1 "raise FBRMS_ABI_VERSION" "$f/removed.so" || return 1
    expect 0 "1 function(s) not in the baseline yet" "$f/added.so" || return 1
    expect 1 "record its baseline" "$f/grown_bumped.so" || return 1
    # A bless cannot hide a missing bump; after the bump it records the new baseline.
    if bash "$HERE/check.sh" --bless "$f/grown.so" "$base" >/dev/null; then
        echo "blessed an incompatible change under the same SONAME"
        return 1
    fi
    bash "$HERE/check.sh" --bless "$f/grown_bumped.so" "$base" >/dev/null || return 1
    expect 0 "has the baseline's ABI" "$f/grown_bumped.so"
}
step "check.sh on a fixture: grown struct and removed function fail, added function passes, bump needs a bless" fixture_test

finish
