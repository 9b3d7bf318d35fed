#!/usr/bin/env bash
# The ABI check: compares the exported ABI of a shared library with a committed baseline
# (libabigail's abidiff, the baseline an abidw XML) and fails on a change that a program
# built against the baseline's header could not survive, unless the ABI version (the
# number at the end of the SONAME, libfbrms.so.N, N = FBRMS_ABI_VERSION) was raised.
#
#   tests/abi/check.sh LIB BASELINE [SUPPRESSIONS]          check
#   tests/abi/check.sh --bless LIB BASELINE [SUPPRESSIONS]  rewrite the baseline
#
# Verdicts (exit 0 = pass, 1 = fail, 2 = the tools failed):
#   - no change, or only added functions, variables or enumerators: pass (compatible; bless
#     to record the additions, so that removing them later is caught);
#   - any other change (a struct grown, shrunk or reordered, a parameter or return type
#     changed, a function removed) with the baseline's SONAME: fail, "bump FBRMS_ABI_VERSION";
#   - the SONAME differs from the baseline's: fail, "bless the baseline of the new version"
#     (the new baseline is what later changes are held to).
# --bless refuses to record an incompatible change under the baseline's SONAME, so that a
# bless cannot hide a missing bump.
# SUPPRESSIONS (a libabigail suppression file) names the types that are opaque to C callers.
set -uo pipefail

bless=0
if [ "${1:-}" = "--bless" ]; then
    bless=1
    shift
fi
if [ $# -lt 2 ]; then
    echo "usage: $0 [--bless] LIB BASELINE [SUPPRESSIONS]" >&2
    exit 2
fi
lib=$1
baseline=$2
supp=()
[ $# -ge 3 ] && supp=(--suppressions "$3")

for tool in abidw abidiff readelf; do
    command -v "$tool" >/dev/null || { echo "abi check: $tool not found (Debian: apt-get install abigail-tools binutils)" >&2; exit 2; }
done
[ -f "$lib" ] || { echo "abi check: no library at $lib" >&2; exit 2; }

soname_of_lib() { readelf -d "$1" | sed -n 's/.*Library soname: \[\(.*\)\]/\1/p'; }
soname_of_baseline() { sed -n "1,3s/.*<abi-corpus [^>]*soname='\([^']*\)'.*/\1/p" "$1" | head -1; }

lib_soname=$(soname_of_lib "$lib")
[ -n "$lib_soname" ] || { echo "abi check: $lib has no SONAME" >&2; exit 2; }

write_baseline() {
    # Locations and ids that do not depend on the build machine or the build order.
    abidw "${supp[@]}" --no-corpus-path --no-comp-dir-path --no-show-locs --type-id-style hash --out-file "$baseline" "$lib" ||
        { echo "abi check: abidw failed on $lib" >&2; exit 2; }
}

# abidiff's exit status is a bit field: 1 error, 2 usage, 4 ABI change, 8 incompatible change.
# Added symbols are left out (--no-added-syms); added enumerators it files as harmless.
compare() {
    report=$(abidiff --no-added-syms "${supp[@]}" "$baseline" "$lib" 2>&1)
    status=$?
    if [ $((status & 3)) -ne 0 ]; then
        echo "$report" >&2
        echo "abi check: abidiff failed (status $status)" >&2
        exit 2
    fi
}

if [ ! -f "$baseline" ]; then
    if [ "$bless" -eq 1 ]; then
        write_baseline
        echo "abi check: baseline $baseline written for $lib_soname"
        exit 0
    fi
    echo "abi check: FAIL: no baseline at $baseline; write it with $0 --bless $lib $baseline${3:+ $3}"
    exit 1
fi
base_soname=$(soname_of_baseline "$baseline")
compare

if [ "$bless" -eq 1 ]; then
    if [ "$status" -ne 0 ] && [ "$lib_soname" = "$base_soname" ]; then
        echo "$report"
        echo "abi check: FAIL: refusing to bless an incompatible change under the same SONAME $lib_soname: raise FBRMS_ABI_VERSION (src/capi/mod.rs) first"
        exit 1
    fi
    write_baseline
    echo "abi check: baseline $baseline written for $lib_soname (was $base_soname)"
    exit 0
fi

if [ "$lib_soname" != "$base_soname" ]; then
    echo "abi check: FAIL: the library is $lib_soname, the baseline $base_soname: the ABI version was raised; record its baseline with $0 --bless $lib $baseline${3:+ $3}"
    exit 1
fi
if [ "$status" -ne 0 ]; then
    echo "$report"
    echo "abi check: FAIL: the exported ABI changed incompatibly (above) but the SONAME is still $lib_soname: raise FBRMS_ABI_VERSION (src/capi/mod.rs), then bless the new baseline"
    exit 1
fi
added=$(abidiff "${supp[@]}" "$baseline" "$lib" 2>&1 | sed -n 's/^Functions changes summary: .*, \([0-9]*\) Added function.*/\1/p')
if [ -n "$added" ] && [ "$added" != "0" ]; then
    echo "abi check: pass: $lib_soname keeps the baseline's ABI, plus $added function(s) not in the baseline yet (compatible; bless to record them)"
else
    echo "abi check: pass: $lib_soname has the baseline's ABI"
fi
exit 0
