#!/usr/bin/env python3
"""Writes a five-axis CAM-like program of N feed blocks (the same as parser_benchmark's)."""
import math
import sys

def main():
    n = int(sys.argv[1])
    out = sys.stdout if len(sys.argv) < 3 else open(sys.argv[2], "w")
    out.write("%\nO1000\nG21 G90 G17 G54 G94\nG00 X0. Y0. Z50.\n")
    for i in range(n):
        t = i * 1e-3
        out.write("G01 X%.4f Y%.4f Z%.4f A%.3f B%.3f F%d\n" % (
            120 * math.cos(t), 80 * math.sin(1.3 * t), -10 + 5 * math.sin(0.7 * t),
            25 * math.sin(0.5 * t), 40 * math.cos(0.3 * t), 1500 + (i % 7) * 10))
    out.write("M30\n%\n")

main()
