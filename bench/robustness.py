#!/usr/bin/env python3
"""Robustness of the compensation to a machine unlike its model: each shipped piece is corrected
once with the default ab-table, then the original and the corrected program are predicted on
held-out machines whose servo values (position and velocity gains, feed-forward, motor and load
inertia, friction) are each scaled by 1 + d u, u uniform in [-1, 1] from a seeded generator, and
measured by `estimate --final` against the original program. Prints the cut of ND MAX and RMS
per machine and a summary line per piece and spread, as Markdown.

Usage: bench/robustness.py [build-dir] [--spreads 0.02,0.05,0.15] [--seeds 5] [compensate options...]
"""
import json
import os
import random
import re
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
KEYS = ("position_gain", "velocity_feedforward", "acceleration_feedforward", "velocity_gain", "motor_inertia",
        "load_mass", "load_inertia", "viscous_friction", "coulomb_friction", "static_friction")


def perturbed(text, spread, seed):
    """The machine text with every servo value of KEYS scaled by its own factor."""
    rng = random.Random(seed)
    coulomb = [1.0]
    def scale(match):
        # The breakaway (static) friction keeps its ratio to the Coulomb friction before it.
        factor = coulomb[0] if match.group(1).startswith("static") else 1 + spread * rng.uniform(-1, 1)
        if match.group(1).startswith("coulomb"):
            coulomb[0] = factor
        return f"{match.group(1)}{float(match.group(2)) * factor:.6g}"
    pattern = re.compile(r"^((?:%s) = )([0-9.eE+-]+)" % "|".join(KEYS), re.M)
    return pattern.sub(scale, text)


def measure(ndcomp, program, original, machine, work):
    trace, errors, summary = (os.path.join(work, n) for n in ("t.csv", "e.csv", "s.json"))
    subprocess.run([ndcomp, "simulate", program, "-m", machine, "-o", trace, "-q"], check=True)
    subprocess.run([ndcomp, "estimate", trace, "--program", original, "-m", machine, "--final", "-o", errors,
                    "--summary", summary, "-q"], check=True, stdout=subprocess.DEVNULL)
    with open(summary) as f:
        j = json.load(f)
    return j["nd_mm"]["max"], j["nd_mm"]["rms"]


def main():
    args = sys.argv[1:]
    build = args.pop(0) if args and not args[0].startswith("--") else "build"
    spreads, seeds = [0.02, 0.05, 0.15], 5
    while args and args[0] in ("--spreads", "--seeds"):
        key, value = args.pop(0), args.pop(0)
        if key == "--spreads":
            spreads = [float(v) for v in value.split(",")]
        else:
            seeds = int(value)
    ndcomp = os.path.join(build, "programs", "ndcomp")
    with open(os.path.join(HERE, "..", "machines", "ab-table.toml")) as f:
        nominal = f.read()
    print("| piece | spread | machines | ND MAX cut: min / median / max | ND RMS cut: min / median / max | worse than uncompensated |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as work:
        for piece in ("s-path", "butterfly"):
            original = os.path.join(HERE, "..", "examples", piece + ".nc")
            corrected = os.path.join(work, piece + "_comp.nc")
            subprocess.run([ndcomp, "compensate", original, "-o", corrected] + args, check=True,
                           stdout=subprocess.DEVNULL)
            for spread in spreads:
                cuts_max, cuts_rms, worse = [], [], 0
                for seed in range(1, seeds + 1):
                    machine = os.path.join(work, "machine.toml")
                    with open(machine, "w") as f:
                        f.write(perturbed(nominal, spread, seed))
                    b_max, b_rms = measure(ndcomp, original, original, machine, work)
                    a_max, a_rms = measure(ndcomp, corrected, original, machine, work)
                    cuts_max.append(100 * (1 - a_max / b_max))
                    cuts_rms.append(100 * (1 - a_rms / b_rms))
                    worse += a_max > b_max or a_rms > b_rms
                    print(f"<!-- {piece} spread {spread} seed {seed}: ND MAX {b_max:.5f} -> {a_max:.5f}, "
                          f"RMS {b_rms:.5f} -> {a_rms:.5f} mm -->", flush=True)
                def stats(v):
                    v = sorted(v)
                    return f"{v[0]:.1f} / {v[len(v) // 2]:.1f} / {v[-1]:.1f} %"
                print(f"| {piece} | +-{100 * spread:g} % | {seeds} | {stats(cuts_max)} | {stats(cuts_rms)} | {worse} |",
                      flush=True)


if __name__ == "__main__":
    main()
