#!/usr/bin/env bash
# The main job on the shipped data, as far as ndcomp goes today: set up, make the S test piece
# for the default machine (ab-table), check it, show that parse -> emit reproduces it byte for
# byte, predict how the machine moves it and measure its ND contouring error. (With the
# compensator it becomes the compensation of it.)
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
"$ndcomp" simulate "$out/s-path.nc" -o "$out/trace.csv"
"$ndcomp" estimate "$out/trace.csv" --program "$out/s-path.nc" -o "$out/errors.csv"
"$ndcomp" compensate "$out/s-path.nc" -o "$out/s-path-compensated.nc"
