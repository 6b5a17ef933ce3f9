#!/usr/bin/env bash
# The main job on the shipped data: set up, make the S test piece for the default machine
# (ab-table), check it, show that parse -> emit reproduces it byte for byte, predict how the
# machine moves it, measure its ND contouring error, compensate it and write the report of it.
# The corrected program, its summary, the report and its plots stay in build/main-job/.
set -euo pipefail
cd "$(dirname "$0")/.."
# NDCOMP_PREBUILT=1: build/programs/ndcomp as it is, no set-up (the README's test runs the job so).
[[ "${NDCOMP_PREBUILT:-}" == 1 ]] || scripts/bootstrap.sh build
ndcomp=build/programs/ndcomp
out=build/main-job
rm -rf "$out"
mkdir -p "$out/plots"
"$ndcomp" testpiece s-path -o "$out/s-path.nc"
cmp "$out/s-path.nc" examples/s-path.nc && echo "testpiece: $out/s-path.nc is the shipped examples/s-path.nc"
"$ndcomp" check "$out/s-path.nc"
"$ndcomp" check "$out/s-path.nc" --emit "$out/roundtrip.nc" >/dev/null
cmp "$out/s-path.nc" "$out/roundtrip.nc" && echo "round trip: re-emitted byte-identical"
"$ndcomp" simulate "$out/s-path.nc" -o "$out/trace.csv"
"$ndcomp" estimate "$out/trace.csv" --program "$out/s-path.nc" -o "$out/errors.csv"
"$ndcomp" compensate "$out/s-path.nc" -o "$out/s-path-compensated.nc" --summary "$out/compensation.json"
"$ndcomp" report --original "$out/s-path.nc" --compensated "$out/s-path-compensated.nc" \
  --compensation "$out/compensation.json" -o "$out/report.html" --png "$out/plots"
echo "report: $out/report.html (plots as PNG in $out/plots/)"
