#!/usr/bin/env python3
"""The real path, end to end: a held-out "true" ab-table (every servo value of
bench/robustness.py scaled by up to +-15 %, seeded), a log of it on an identification program
(bench/gen_excitation.py) with 1 um of Gaussian noise on the actual positions (1e-5 rad on the
rotary axes), `identify` from that log starting at the shipped values, `compensate` of each
shipped piece with the identified machine, and both the original and the corrected program
predicted on the TRUE machine and measured by `estimate --final` against the original program.
Also shown: the same compensation done with the nominal machine (no identification).

With --with-truth, two more columns tell the identification apart from the compensator: the
compensation made with the true machine itself, and with a model that has only the values the
default fit identifies (position gain, velocity feed-forward, load, friction) taken from the truth.

Usage: bench/end_to_end.py [build-dir] [--seeds 3] [--spread 0.15] [--with-truth] [identify options...]
"""
import json
import math
import os
import random
import re
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from robustness import measure, perturbed  # noqa: E402


def noisy(trace, log, seed):
    """The log the controller would export: t, the command and actual axes, noise on the actual."""
    rng = random.Random(seed)
    with open(trace) as f, open(log, "w") as out:
        header = f.readline().rstrip("\n").split(",")
        keep = [i for i, h in enumerate(header) if h == "t" or h[1:] in ("_cmd", "_act") and h[0].isupper()]
        out.write(",".join(header[i] for i in keep) + "\n")
        for line in f:
            v = line.rstrip("\n").split(",")
            row = []
            for i in keep:
                h = header[i]
                if h.endswith("_act"):
                    sigma = math.degrees(1e-5) if h[0] in "ABC" else 1e-3
                    row.append(f"{float(v[i]) + rng.gauss(0, sigma):.7f}")
                else:
                    row.append(v[i])
            out.write(",".join(row) + "\n")


FITTED = ("position_gain", "velocity_feedforward", "load_mass", "load_inertia", "coulomb_friction", "static_friction")


def with_values_of(text, source, keys):
    """`text` with the servo values of `keys` taken from `source` (same layout, other numbers)."""
    pattern = re.compile(r"^(\w+) = ([0-9.eE+-]+)", re.M)
    theirs = iter(pattern.finditer(source))
    def take(match):
        other = next(theirs)
        return other.group(0) if match.group(1) in keys else match.group(0)
    return pattern.sub(take, text)


def main():
    args = sys.argv[1:]
    build = args.pop(0) if args and not args[0].startswith("--") else "build"
    seeds, spread, with_truth = 3, 0.15, False
    while args and args[0] in ("--seeds", "--spread", "--with-truth"):
        key = args.pop(0)
        if key == "--with-truth":
            with_truth = True
            continue
        value = args.pop(0)
        seeds, spread = (int(value), spread) if key == "--seeds" else (seeds, float(value))
    ndcomp = os.path.join(build, "programs", "ndcomp")
    with open(os.path.join(HERE, "..", "machines", "ab-table.toml")) as f:
        nominal = f.read()
    extra = " true model: ND MAX, cut | RMS cut | fitted values of the truth: ND MAX, cut | RMS cut |" if with_truth else ""
    print("| true machine | piece | ND MAX uncompensated | identified model: ND MAX, cut | RMS cut | nominal model: ND MAX, cut | RMS cut |" + extra)
    print("|---|---|---|---|---|---|---|" + ("---|---|---|---|" if with_truth else ""))
    with tempfile.TemporaryDirectory() as work:
        excite = os.path.join(work, "excite.nc")
        subprocess.run([sys.executable, os.path.join(HERE, "gen_excitation.py"), excite], check=True)
        for seed in range(1, seeds + 1):
            truth, identified = os.path.join(work, "truth.toml"), os.path.join(work, "identified.toml")
            truth_text = perturbed(nominal, spread, 100 + seed)
            with open(truth, "w") as f:
                f.write(truth_text)
            fitted_of_truth = os.path.join(work, "fitted_of_truth.toml")
            with open(fitted_of_truth, "w") as f:
                f.write(with_values_of(nominal, truth_text, FITTED))
            trace, log = os.path.join(work, "trace.csv"), os.path.join(work, "log.csv")
            subprocess.run([ndcomp, "simulate", excite, "-m", truth, "-o", trace, "-q"], check=True)
            noisy(trace, log, seed)
            subprocess.run([ndcomp, "identify", log, "-o", identified] + args, check=True, stdout=subprocess.DEVNULL)
            for piece in ("s-path", "butterfly"):
                original = os.path.join(HERE, "..", "examples", piece + ".nc")
                b_max, b_rms = measure(ndcomp, original, original, truth, work)
                cells = []
                for model in (identified, "ab-table") + ((truth, fitted_of_truth) if with_truth else ()):
                    corrected = os.path.join(work, "c.nc")
                    subprocess.run([ndcomp, "compensate", original, "-m", model, "-o", corrected], check=True,
                                   stdout=subprocess.DEVNULL)
                    a_max, a_rms = measure(ndcomp, corrected, original, truth, work)
                    cells.append(f"{a_max:.5f}, {100 * (1 - a_max / b_max):.1f} % | {100 * (1 - a_rms / b_rms):.1f} %")
                print(f"| +-{100 * spread:g} %, seed {seed} | {piece} | {b_max:.5f} | {' | '.join(cells)} |", flush=True)


if __name__ == "__main__":
    main()
