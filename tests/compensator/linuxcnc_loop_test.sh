#!/usr/bin/env bash
# The machine in the loop on LinuxCNC itself (bench/linuxcnc_loop.sh, ../shared/linuxcnc-sim):
# the S-path run, logged by halsampler, corrected from the log, three times. Its planner blends
# the blocks and its drives are not the model's: measured 2026-12-18, ND MAX 0.1268 -> 0.0049 mm,
# classical MAX 0.2462 -> 0.0063 mm, form 0.2536 -> 0.0098 mm. Each run no worse than the one
# before in any of ND MAX, RMS, classical MAX and form, and the third 90 % below the original's.
# Usage: linuxcnc_loop_test.sh BUILD_DIR SOURCE_DIR LINUXCNC_SIM_DIR
set -euo pipefail
build=$(realpath "$1") source=$(realpath "$2") kit=$(realpath "$3")
out=$(mktemp)
trap 'rm -f "$out"' EXIT
"$source/bench/linuxcnc_loop.sh" "$build" 3 "$kit" > "$out"
cat "$out"
python3 - "$out" <<'PY'
import sys
rows = [list(map(float, l.split()[1:])) for l in open(sys.argv[1]) if l.split()[0].isdigit()]
assert len(rows) == 4, rows
names = ("ND MAX", "ND RMS", "classical MAX", "form 2 xi")
failed = [f"run {k}: {n} {rows[k][i]:.6f} > run {k - 1}'s {rows[k - 1][i]:.6f}"
          for k in range(1, 4) for i, n in enumerate(names) if rows[k][i] > rows[k - 1][i]]
failed += [f"run 3: {n} cut {100 * (1 - rows[3][i] / rows[0][i]):.1f} % < 90 %"
           for i, n in enumerate(names) if rows[3][i] > 0.1 * rows[0][i]]
sys.exit("\n".join(failed) if failed else 0)
PY
