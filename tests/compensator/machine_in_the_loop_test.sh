#!/usr/bin/env bash
# The machine in the loop (issue 21): bench/machine_in_the_loop.sh, two runs of "run the
# machine, log, compensate" on each plant of bench/plants.py with both test pieces (noisy logs
# without block or tool-tip columns). No run may be worse than the original in form 2 xi or
# classical MAX; the first run must cut both by 90 % on the plants whose drives differ from the
# model in their feed-forward, a delay or their feedback, and by 70 % on the others (a P-only
# velocity loop, 5x friction with backlash, a resonance: 73-93 % measured 2026-12-18).
# Usage: machine_in_the_loop_test.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$(realpath "$1") source=$(realpath "$2")
out=$(mktemp)
trap 'rm -f "$out"' EXIT
"$source/bench/machine_in_the_loop.sh" "$build" 2 > "$out"
cat "$out"
python3 - "$out" <<'PY'
import sys
rows = [l.split() for l in open(sys.argv[1]) if l.strip() and not l.startswith("plant")]
first, runs, failed = {}, 0, []
for r in rows:
    plant, piece, run, form, clas = r[0], r[1], int(r[2]), float(r[3]), float(r[4])
    if run == 0:
        first[plant, piece] = (form, clas)
        continue
    runs += 1
    form0, clas0 = first[plant, piece]
    if form > form0 or clas > clas0:
        failed.append(f"{plant} {piece} run {run} worse than the original")
    if run == 1:
        least = 90 if plant in ("model", "rotary-ff", "delay", "motor-feedback") else 70
        for name, now, before in (("form", form, form0), ("classical MAX", clas, clas0)):
            if 100 * (1 - now / before) < least:
                failed.append(f"{plant} {piece} run 1: {name} cut {100 * (1 - now / before):.1f} % < {least} %")
assert runs == 2 * 2 * 7, runs
if failed:
    sys.exit("\n".join(failed))
print(f"{runs} runs, none worse than the original")
PY
