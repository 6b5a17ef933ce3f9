#!/usr/bin/env bash
# The main job on the shipped data, as far as ndcomp goes today: set up, make the S test piece
# for the default machine (ab-table), check it, and show that parse -> emit reproduces it byte
# for byte. (With the predictor, estimator and compensator it becomes the compensation of it.)
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/bootstrap.sh build
ndcomp=build/programs/ndcomp
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
"$ndcomp" testpiece s-path -o "$out/s-path.nc"
cmp "$out/s-path.nc" examples/s-path.nc && echo "testpiece: $out/s-path.nc is the shipped examples/s-path.nc"
"$ndcomp" check "$out/s-path.nc"
"$ndcomp" check "$out/s-path.nc" --emit "$out/roundtrip.nc" >/dev/null
cmp "$out/s-path.nc" "$out/roundtrip.nc" && echo "round trip: re-emitted byte-identical"
