#!/usr/bin/env bash
# The README's "Many programs" example: examples/batch/compensate-all.sh over its three
# programs (examples/batch/programs) and two machines with GNU parallel. Every job is in the
# summary once with its exit code (as GNU parallel's job log has it too), the failures with
# ndcomp's message at its line, and each written program and summary are those of ndcomp
# compensate run on its own.
# Usage: parallel_test.sh NDCOMP SOURCE_DIR
set -euo pipefail
ndcomp=$(realpath "$1") source=$(realpath "$2")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cp -r "$source/examples" "$work/examples"  # as the README runs it, from the source folder
cd "$work"
status=0
NDCOMP=$ndcomp examples/batch/compensate-all.sh examples/batch/programs out ab-table head-table > table.txt || status=$?
cat table.txt
[ "$status" -eq 1 ] || { echo "exit $status, expected 1 (jobs failed)"; exit 1; }
"$ndcomp" compensate examples/batch/programs/ramp.nc -m head-table -o ramp-head.nc -q --json > ramp-head.json
"$ndcomp" compensate examples/batch/programs/tilt.nc -m ab-table -o tilt-ab.nc -q --json > tilt-ab.json
cmp ramp-head.nc out/head-table/ramp.nc
cmp tilt-ab.nc out/ab-table/tilt.nc
python3 - <<'PY'
import csv, json
jobs = [json.loads(line) for line in open("out/summary.jsonl")]
found = {(j["program"].split("/")[-1], j["machine"]): j for j in jobs}
assert len(jobs) == 6 and len(found) == 6, [(j["program"], j["machine"]) for j in jobs]
expected = {("ramp.nc", "ab-table"): 0, ("ramp.nc", "head-table"): 0, ("tilt.nc", "ab-table"): 0,
            ("tilt.nc", "head-table"): 1, ("too-far.ngc", "ab-table"): 1, ("too-far.ngc", "head-table"): 1}
for key, code in expected.items():
    j = found[key]
    assert j["exit"] == code, (key, j["exit"], j["error"])
    assert (j["result"] == "failed") == (code != 0), (key, j["result"])
    assert (j["summary"] is None) == (code != 0), key
for m, limit in (("ab-table", "-300.0000 .. 300.0000"), ("head-table", "-800.0000 .. 800.0000")):
    error = found[("too-far.ngc", m)]["error"]
    assert error == f"examples/batch/programs/too-far.ngc:5: error: X 900.0000 mm is outside its limits {limit} mm", error
assert "does not have" in found[("tilt.nc", "head-table")]["error"]
assert found[("ramp.nc", "head-table")]["summary"] == json.load(open("ramp-head.json"))
assert found[("tilt.nc", "ab-table")]["summary"] == json.load(open("tilt-ab.json"))
# GNU parallel's own record of the exit codes agrees.
log = {tuple(r["Command"].split()[1:3]): int(r["Exitval"]) for r in csv.DictReader(open("out/jobs.tsv"), delimiter="\t")}
for (name, m), code in expected.items():
    program = next(p for p, mm in log if p.endswith("/" + name) and mm == m)
    assert log[(program, m)] == code, (name, m, log)
print("6 jobs as expected")
PY
grep -q "^6 jobs: 3 written, 3 failed$" table.txt
