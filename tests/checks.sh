# Shared by the shell-driven test parts (tests/cpp/run.sh, tests/abi/run.sh), sourced after
# `passed=0; failed=0`: counting steps, the closing count line, and installing missing
# Debian packages.

step() { # step NAME COMMAND...: runs one check, counts it
    local name="$1"
    shift
    echo "=== $name"
    if "$@"; then
        passed=$((passed + 1))
        echo "--- ok: $name"
    else
        failed=$((failed + 1))
        echo "--- FAILED: $name"
        return 1
    fi
}

finish() {
    echo "$passed passed, $failed failed"
    [ "$failed" -eq 0 ]
    exit $?
}

install_missing() { # install_missing PACKAGE...: apt-get installs them (none: nothing), or fails the part
    [ "$#" -gt 0 ] || return 0
    echo "installing: $*"
    export DEBIAN_FRONTEND=noninteractive
    if ! { apt-get update -qq && apt-get install -y -qq "$@" >/dev/null; }; then
        echo "cannot install $*"
        failed=$((failed + 1))
        finish
    fi
}
