#!/usr/bin/env bash
# Compensates every NC program (*.nc, *.ngc, *.tap) of the folder PROGRAMS for every MACHINE
# with GNU parallel: one ndcomp process per program and machine, one per core at a time (each
# on one thread, unless NDCOMP_THREADS says otherwise). Each
# job's files as compensate-one.sh writes them, GNU parallel's job log in OUT/jobs.tsv, and
# OUT/summary.jsonl as collect.py writes it. Exits 0 when every job did, 1 otherwise.
# Usage: compensate-all.sh PROGRAMS OUT MACHINE... [-- ndcomp compensate options...]
set -euo pipefail
if [ $# -lt 3 ]; then
  echo "usage: $0 PROGRAMS OUT MACHINE... [-- ndcomp compensate options...]" >&2
  exit 2
fi
here=$(cd "$(dirname "$0")" && pwd)
programs=$1 out=$2
shift 2
machines=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do machines+=("$1"); shift; done
[ $# -gt 0 ] && shift  # the --
mkdir -p "$out"
export NDCOMP_THREADS=${NDCOMP_THREADS:-1}
find "$programs" -maxdepth 1 -type f \( -name '*.nc' -o -name '*.ngc' -o -name '*.tap' \) -print0 | sort -z |
  parallel --will-cite -0 --halt never --joblog "$out/jobs.tsv" \
    "$here/compensate-one.sh" {1} {2} "$out" "$@" :::: - ::: "${machines[@]}" || true
python3 "$here/collect.py" "$out"
