#!/usr/bin/env python3
"""Gathers a batch's jobs (compensate-one.sh's files under OUT/<machine>/) into
OUT/summary.jsonl, one JSON object per line and job, in file order:
  {"program": ..., "machine": ..., "exit": 0|1|2, "result": "corrected"|"unchanged"|"failed",
   "summary": <ndcomp's --json summary, or null>, "error": <ndcomp's messages, or null>}
and prints a table of them. Exits 0 when every job exited 0, 1 otherwise.
Usage: collect.py OUT"""
import json
import pathlib
import sys


def job(exit_file):
    code, program, machine = (exit_file.read_text().splitlines() + ["", "", ""])[:3]
    code = code.strip() or "1"
    base = exit_file.with_suffix("")
    summary_file, err_file = (base.with_name(base.name + suffix) for suffix in (".json", ".err"))
    text = summary_file.read_text() if summary_file.exists() else ""
    summary = json.loads(text) if code == "0" and text.strip() else None
    err = err_file.read_text().strip() if err_file.exists() else ""
    if summary is None:
        result = "failed"
    else:
        result = "unchanged" if summary["best"] == 0 else "corrected"
    return {"program": program, "machine": machine, "exit": int(code), "result": result, "summary": summary,
            "error": err or None}


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    out = pathlib.Path(sys.argv[1])
    jobs = [job(f) for f in sorted(out.glob("*/*.exit"))]
    with open(out / "summary.jsonl", "w") as f:
        for j in jobs:
            f.write(json.dumps(j, separators=(",", ":")) + "\n")
    for j in jobs:
        s = j["summary"]
        if s:
            first, best = s["iterations"][0], s["iterations"][s["best"]]
            figures = f"ND MAX {first['nd_max_mm']:.4f} -> {best['nd_max_mm']:.4f} mm"
            if s["unchanged"]:
                figures += f" ({s['unchanged']})"
        else:
            figures = (j["error"] or "").splitlines()[0] if j["error"] else ""
        print(f"{pathlib.Path(j['machine']).stem:<12} {pathlib.Path(j['program']).name:<28} {j['result']:<10} {figures}")
    failed = sum(j["result"] == "failed" for j in jobs)
    print(f"{len(jobs)} jobs: {len(jobs) - failed} written, {failed} failed")
    sys.exit(1 if failed else 0)


main()
