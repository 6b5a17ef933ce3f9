#!/bin/sh
# The paper's Table 2 with ndcomp's numbers: the shipped S-path and butterfly on the default
# machine, uncompensated and compensated (objective part, the default; nd and classic for comparison),
# each corrected program predicted by `simulate` and measured by `estimate --final` against the
# ORIGINAL program. Usage: bench/table2.sh [build-dir] [compensate options...]
set -eu
build=${1:-build}
[ $# -gt 0 ] && shift
ndcomp="$build/programs/ndcomp"
here=$(dirname "$0")
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
measure() {  # program original -> "nd_max nd_rms classic_max classic_rms orient_max form"
  "$ndcomp" simulate "$1" -o "$dir/t.csv" -q
  "$ndcomp" estimate "$dir/t.csv" --program "$2" --final -o "$dir/e.csv" --summary "$dir/s.json" -q >/dev/null
  python3 -c 'import json,sys; j=json.load(open(sys.argv[1])); print(j["nd_mm"]["max"], j["nd_mm"]["rms"], j["classic_mm"]["max"], j["classic_mm"]["rms"], j["orient_err_deg"]["max"], j["form_error_mm"])' "$dir/s.json"
}
printf '| path | objective | ND MAX | ND RMS | MAX cut | RMS cut | classical MAX | classical RMS | orientation MAX [deg] | form 2 xi | iterations, time |\n'
printf '|---|---|---|---|---|---|---|---|---|---|---|\n'
for piece in s-path butterfly; do
  original="$here/../examples/$piece.nc"
  set -- $(measure "$original" "$original")
  before_max=$1 before_rms=$2
  printf '| %s | none | %.4f | %.4f | | | %.4f | %.4f | %.3f | %.4f | |\n' "$piece" "$1" "$2" "$3" "$4" "$5" "$6"
  for objective in part nd classic; do
    start=$(date +%s.%N)
    "$ndcomp" compensate "$original" --objective "$objective" -o "$dir/c.nc" --summary "$dir/c.json" >/dev/null
    end=$(date +%s.%N)
    runs=$(python3 -c 'import json,sys; j=json.load(open(sys.argv[1])); print(len(j["iterations"]) - 1, "best", j["best"])' "$dir/c.json")
    set -- $(measure "$dir/c.nc" "$original")
    printf '| %s | %s | %.4f | %.4f | %.1f %% | %.1f %% | %.4f | %.4f | %.3f | %.4f | %s, %.1f s |\n' "$piece" "$objective" \
      "$1" "$2" "$(echo "100 * (1 - $1 / $before_max)" | bc -l)" "$(echo "100 * (1 - $2 / $before_rms)" | bc -l)" \
      "$3" "$4" "$5" "$6" "$runs" "$(echo "$end - $start" | bc -l)"
  done
done
