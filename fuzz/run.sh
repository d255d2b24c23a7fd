#!/usr/bin/env bash
# Run one fuzz target for a while: fuzz/run.sh TARGET SECONDS [libFuzzer options...]
#
# TARGET is cpp, parse, render, raster, rs3, nff, obj or tile. The corpus is
# fuzz/corpus/TARGET, seeded with the conformance scenes (for raster, their
# image files; for rs3, also tests/scenes/rs3; for nff, the NFF scenes of
# tests/scenes/nff; for obj, the meshes of tests/scenes/obj; for tile, tiles
# rendered here) and the inputs kept in tests/fuzz-regressions. Crashes, timeouts and
# out-of-memory inputs go to fuzz/artifacts/TARGET/. The fuzzer runs at the
# lowest priority, in fuzz/work/, which holds copies of the data files the
# scenes name (hill.hf, planet.map, pattern.mtv, ...) so that mutated scenes
# reach the file readers.
#
# Exit status: 0 when the run found nothing, 1 when it found a crash (the
# input is printed), 2 when it could not run.
set -uo pipefail

here="$(cd "$(dirname "$0")" && pwd)"
repo="$(cd "$here/.." && pwd)"
target="${1:?usage: fuzz/run.sh TARGET SECONDS [libFuzzer options]}"
seconds="${2:?usage: fuzz/run.sh TARGET SECONDS [libFuzzer options]}"
shift 2

case "$target" in
cpp | parse | render | raster | rs3 | nff | obj | tile) ;;
*)
    echo "fuzz/run.sh: unknown target $target (cpp, parse, render, raster, rs3, nff, obj, tile)" >&2
    exit 2
    ;;
esac

# cargo-fuzz passes nightly-only flags (-Zsanitizer...); on a stable
# toolchain this lets them through.
export RUSTC_BOOTSTRAP=1
# Release build with overflow checks and debug assertions, no sanitizer:
# the code is safe Rust, so AddressSanitizer would only halve the speed.
build_flags=(-O -a -s none)

if ! command -v cargo-fuzz >/dev/null 2>&1; then
    echo "fuzz/run.sh: cargo-fuzz is not installed (cargo install cargo-fuzz --locked)" >&2
    exit 2
fi
(cd "$here" && nice -n 19 cargo fuzz build "${build_flags[@]}" "$target") || {
    echo "fuzz/run.sh: building the fuzz target $target failed" >&2
    exit 2
}
bin="$here/target/x86_64-unknown-linux-gnu/release/$target"

# Seeds and data files.
scenes=""
for d in "$repo/../shared/conformance/scenes" "${RAYSHADE_CONFORMANCE:-/nonexistent}/scenes"; do
    [ -d "$d" ] && scenes="$d"
done
corpus="$here/corpus/$target"
work="$here/work"
artifacts="$here/artifacts/$target"
mkdir -p "$corpus" "$work" "$artifacts"
seed() { # copy $1 into the corpus under a content name (no duplicates)
    [ -f "$1" ] || return 0
    cp "$1" "$corpus/seed-$(sha1sum <"$1" | cut -c1-16)"
}
# The targets that read rayshade text are seeded with rayshade scenes.
case "$target" in
cpp | parse | render | rs3) reads_scenes=yes ;;
*) reads_scenes=no ;;
esac
if [ -n "$scenes" ]; then
    for f in "$scenes"/*/*; do
        case "$f" in
        *.ray) [ "$reads_scenes" = yes ] && seed "$f" ;;
        *.mtv) [ "$target" = raster ] && seed "$f" ;;
        esac
        cp "$f" "$work/" 2>/dev/null
    done
else
    echo "fuzz/run.sh: no conformance scenes found; seeding from tests/ only" >&2
fi
for f in "$repo"/tests/bad/*.ray "$repo"/examples/*.ray; do
    [ "$reads_scenes" = yes ] && seed "$f"
done
if [ "$target" = rs3 ]; then
    for f in "$repo"/tests/scenes/rs3/*; do
        case "$f" in
        *.ray) seed "$f" ;;
        *) cp "$f" "$work/" ;;
        esac
    done
fi
if [ "$target" = nff ]; then
    for f in "$repo"/tests/scenes/nff/*.nff "$repo"/tests/scenes/nff/bad/*.nff; do
        seed "$f"
    done
fi
if [ "$target" = obj ]; then
    # Each mesh, and each with its library after a NUL (what the target
    # gives every mtllib).
    for f in "$repo"/tests/scenes/obj/*.obj; do
        seed "$f"
        lib="${f%.obj}.mtl"
        if [ -f "$lib" ]; then
            { cat "$f"; printf '\0'; cat "$lib"; } >"$work/seed-with-mtl"
            seed "$work/seed-with-mtl"
        fi
    done
fi
for f in "$repo"/tests/fuzz-regressions/"$target"/*; do
    seed "$f"
done
if [ "$target" = raster ]; then
    # A few tiny pictures in every format the texture reader accepts.
    printf 'screen 6 4\nsphere 1 0 0 0\n' >"$work/seed-scene.ray"
    for ext in png rle mtv ppm exr; do
        (cd "$work" && "$repo/target/release/rayshade" -q -O "seed.$ext" seed-scene.ray 2>/dev/null) &&
            seed "$work/seed.$ext"
    done
fi

if [ "$target" = tile ]; then
    # Tiles of a tiny frame, with and without supersampling and alpha.
    printf 'screen 6 5\nsample 2\nlight 1 point 5 -5 5\nsphere 1 0 0 0\n' >"$work/seed-scene.ray"
    for args in "--tile 1/2" "--tile 2/2 -a -m" "-S 1 -G 2.2 --tile 3/3"; do
        # shellcheck disable=SC2086
        (cd "$work" && "$repo/target/release/rayshade" -q $args -O seed.png seed-scene.ray 2>/dev/null)
    done
    for f in "$work"/seed.tile-*.rstile; do
        seed "$f"
    done
fi

dict=()
case "$target" in
nff) dict=(-dict="$here/nff.dict") ;;
obj) dict=(-dict="$here/obj.dict") ;;
raster) ;;
tile) dict=(-dict="$here/tile.dict") ;;
*) dict=(-dict="$here/rayshade.dict") ;;
esac

log="$artifacts/last-run.log"
echo "fuzz/run.sh: $target for ${seconds}s (corpus $(ls "$corpus" | wc -l) files, log $log)"
(
    cd "$work" &&
        nice -n 19 "$bin" "$corpus" \
            -max_total_time="$seconds" -timeout=20 -rss_limit_mb=3072 -max_len=8192 \
            -print_final_stats=1 -artifact_prefix="$artifacts/" "${dict[@]}" "$@"
) >"$log" 2>&1
status=$?
grep -E "^stat::number_of_executed_units|^stat::peak_rss_mb|Done [0-9]+ runs" "$log"
if [ $status -ne 0 ]; then
    echo "fuzz/run.sh: $target FOUND A PROBLEM (exit $status); the end of the log:" >&2
    tail -40 "$log" >&2
    for a in $(grep -oE "Test unit written to [^ ]+" "$log" | awk '{print $5}'); do
        echo "--- input $a (escaped):" >&2
        od -c "$a" | head -40 >&2
    done
    exit 1
fi
exit 0
