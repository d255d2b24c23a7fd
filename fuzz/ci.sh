#!/usr/bin/env bash
# A short, bounded fuzz pass for CI: each target for FUZZ_SECONDS (default
# 25) from the conformance scenes and tests/fuzz-regressions.
#
# Exit status: 0 when nothing was found (or when cargo-fuzz cannot be had:
# the pass is skipped with a message), 1 when a target crashed, hung or ran
# out of memory (the input is printed, and kept in fuzz/artifacts/TARGET/),
# 1 too when the targets no longer build.
#
# Cost on the project's 2-core machine: installing cargo-fuzz ~1.5-4 min
# (once per machine), building the targets ~3-5 min from scratch, then
# 8 x FUZZ_SECONDS.
set -uo pipefail

here="$(cd "$(dirname "$0")" && pwd)"
seconds="${FUZZ_SECONDS:-25}"
targets="${FUZZ_TARGETS:-cpp parse render raster rs3 nff obj tile}"

export PATH="$HOME/.cargo/bin:$PATH"
if ! command -v cargo >/dev/null 2>&1; then
    echo "fuzz/ci.sh: no cargo; skipping the fuzz pass"
    exit 0
fi
if ! command -v cargo-fuzz >/dev/null 2>&1; then
    echo "fuzz/ci.sh: installing cargo-fuzz..."
    start=$(date +%s)
    if ! timeout 900 nice -n 19 cargo install cargo-fuzz --locked >/tmp/cargo-fuzz-install.log 2>&1; then
        echo "fuzz/ci.sh: SKIPPED: cargo-fuzz could not be installed (see /tmp/cargo-fuzz-install.log):"
        tail -5 /tmp/cargo-fuzz-install.log
        exit 0
    fi
    echo "fuzz/ci.sh: cargo-fuzz installed in $(($(date +%s) - start))s"
fi
status=0
for t in $targets; do
    "$here/run.sh" "$t" "$seconds"
    case $? in
    0) ;;
    2)
        echo "fuzz/ci.sh: the fuzz target $t could not be built or run" >&2
        status=1
        ;;
    *) status=1 ;;
    esac
done
if [ $status -eq 0 ]; then
    echo "fuzz/ci.sh: no crash, hang or out-of-memory input found"
else
    echo "fuzz/ci.sh: FAILED (inputs in $here/artifacts/; keep each one in tests/fuzz-regressions/TARGET/)" >&2
fi
exit $status
