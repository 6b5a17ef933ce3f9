#!/usr/bin/env bash
# The main job on the shipped example: set up, check the five-axis example program, and show
# that parse -> emit reproduces it byte for byte. (Later: compensation of the S test piece.)
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/bootstrap.sh build
ndcomp=build/programs/ndcomp
example=examples/five_axis_demo.nc
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
"$ndcomp" check "$example"
"$ndcomp" check "$example" --emit "$out/roundtrip.nc" >/dev/null
cmp "$example" "$out/roundtrip.nc" && echo "round trip: $example re-emitted byte-identical"
