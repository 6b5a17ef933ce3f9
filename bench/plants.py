#!/usr/bin/env python3
"""Writes the plants of the machine-in-the-loop study: the shipped ab-table (machines/ab-table.toml)
with drives of another structure than the model's, each a machine file OUT/<plant>.toml. Run on
them, a program shows errors the ab-table model does not predict; `compensate --measured` must
correct them from the logs alone (issue 21).

  p-only-ff            velocity loop P only (no integral), velocity feed-forward 0.6 linear, 0.3 rotary
  rotary-ff            velocity feed-forward 0.3 on the rotary axes (the model: none)
  resonance            motor-load stiffness lowered to modes of 34-49 Hz (the model: 68-142 Hz)
  friction-backlash    5x viscous, Coulomb and static friction; backlash 5 um, 0.01 deg
  motor-feedback       position measured at the motor (semi-closed loop) with backlash 5 um, 0.01 deg
  delay                8 ms between the command and the rotary drives

Usage: plants.py MACHINE_TOML OUT_DIR [plant...]"""
import pathlib
import re
import sys

LINEAR, ROTARY = ("X", "Y", "Z"), ("A", "B")

# plant -> axis -> key -> value, or a function of the model's value.
PLANTS = {
    "p-only-ff": {**{a: {"integral_time": 0, "velocity_feedforward": 0.6} for a in LINEAR},
                  **{a: {"integral_time": 0, "velocity_feedforward": 0.3} for a in ROTARY}},
    "rotary-ff": {a: {"velocity_feedforward": 0.3} for a in ROTARY},
    # A mode's frequency goes with the square root of the stiffness: the ab-table's 142 / 127 /
    # 116 / 68 / 97 Hz (machine show) become 40 / 45 / 49 / 34 / 38 Hz.
    "resonance": {"X": {"stiffness": lambda k: k * (40 / 142.1) ** 2}, "Y": {"stiffness": lambda k: k * (45 / 126.6) ** 2},
                  "Z": {"stiffness": lambda k: k * (49 / 116.3) ** 2}, "A": {"stiffness": lambda k: k * (34 / 67.8) ** 2},
                  "B": {"stiffness": lambda k: k * (38 / 96.8) ** 2}},
    "friction-backlash": {a: {"viscous_friction": lambda v: 5 * v, "coulomb_friction": lambda v: 5 * v,
                              "static_friction": lambda v: 5 * v, "backlash": 0.005 if a in LINEAR else 0.01}
                          for a in LINEAR + ROTARY},
    "motor-feedback": {a: {"position_feedback": 0, "backlash": 0.005 if a in LINEAR else 0.01} for a in LINEAR + ROTARY},
    "delay": {a: {"delay": 0.008} for a in ROTARY},
    "model": {},  # the model itself: the loop's own check
}


def plant(text, name, changes):
    out, axis, pending = [], None, {}

    def flush():
        for key, value in pending.items():  # keys the model's section lacks
            out.append(f"{key} = {value(0) if callable(value) else value}")
        pending.clear()

    for line in text.splitlines():
        section = re.match(r"^\[axes\.([XYZABC])\.servo\]", line)
        if line.startswith("["):
            flush()
            axis = section.group(1) if section else None
            pending.update(changes.get(axis, {}) if section else {})
        key = re.match(r"^(\w+) = ([-0-9.eE+]+)", line)
        if line.startswith("name = "):
            line = f'name = "plant-{name}"'
        elif axis and key and key.group(1) in pending:
            value = pending.pop(key.group(1))
            line = f"{key.group(1)} = {value(float(key.group(2))) if callable(value) else value:.6g}"
        out.append(line)
    flush()
    return "\n".join(out) + "\n"


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    text = pathlib.Path(sys.argv[1]).read_text()
    out = pathlib.Path(sys.argv[2])
    out.mkdir(parents=True, exist_ok=True)
    for name in sys.argv[3:] or PLANTS:
        (out / f"{name}.toml").write_text(plant(text, name, PLANTS[name]))


main()
