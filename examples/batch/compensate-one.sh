#!/usr/bin/env bash
# One job of a batch: compensate PROGRAM for MACHINE into OUT/<machine>/, where <machine> is
# the machine's name (a machine file's name without .toml). Writes <name> (the corrected
# program, or the original written back where ndcomp cannot improve it), <name>.json (its
# summary), <name>.err (ndcomp's messages) and <name>.exit (ndcomp's exit code: 0 written,
# 1 bad input, 2 bad usage; then the program and the machine as given). Exits with ndcomp's
# exit code. Options after OUT go to ndcomp compensate. NDCOMP: the ndcomp to run (default:
# ndcomp on the PATH); NDCOMP_THREADS: its --threads (default: every core).
# Usage: compensate-one.sh PROGRAM MACHINE OUT [ndcomp compensate options...]
set -uo pipefail
if [ $# -lt 3 ]; then
  echo "usage: $0 PROGRAM MACHINE OUT [ndcomp compensate options...]" >&2
  exit 2
fi
program=$1 machine=$2 out=$3
shift 3
name=$(basename "$program")
dir="$out/$(basename "$machine" .toml)"
mkdir -p "$dir" || exit 2
"${NDCOMP:-ndcomp}" ${NDCOMP_THREADS:+--threads "$NDCOMP_THREADS"} compensate "$program" -m "$machine" -o "$dir/$name" -q --json "$@" \
  > "$dir/$name.json" 2> "$dir/$name.err"
code=$?
printf '%s\n%s\n%s\n' "$code" "$program" "$machine" > "$dir/$name.exit"
exit "$code"
