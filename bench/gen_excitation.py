#!/usr/bin/env python3
"""Writes an identification program for the ab-table (about 58 s of motion on the shipped ab-table, waits in position included): every axis back and
forth at slow to fast feeds with short reversals, then all axes together."""
import sys

def main():
    out = sys.stdout if len(sys.argv) < 2 else open(sys.argv[1], "w")
    out.write("G21 G90 G94 G17\nG00 X0 Y0 Z0 A0 B0\n")
    for axis in "XYZAB":
        amplitude = 30.0 if axis in "AB" else 40.0
        for feed in (2000, 5000, 12000):
            out.write(f"G01 {axis}{amplitude:.3f} F{feed}\nG01 {axis}{-amplitude:.3f}\n")
            out.write(f"G01 {axis}{-amplitude + 2:.3f}\nG01 {axis}{-amplitude:.3f}\n")
        out.write(f"G01 {axis}0 F6000\n")
    out.write("G01 X30 Y-25 Z20 A20 B-40 F8000\nG01 X0 Y0 Z0 A0 B0\nM30\n")

main()
