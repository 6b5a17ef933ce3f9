#!/usr/bin/env python3
"""Rewrites the README's CLI reference from the built program's --help (a test checks it)."""
import re
import subprocess
import sys

exe = sys.argv[1] if len(sys.argv) > 1 else "build/programs/ndcomp"
readme = open("README.md").read()
blocks = []


def add(cmd):
    """The help of `ndcomp CMD`, then of each of its subcommands."""
    out = subprocess.run([exe] + cmd.split() + ["--help"], capture_output=True, text=True,
                         check=True).stdout.rstrip("\n")
    blocks.append(f"```text\n$ ndcomp {cmd}--help\n{out}\n```")
    if "Subcommands:" in out:
        for sub in re.findall(r"^  (\w+)\s", out.split("Subcommands:")[1], re.M):
            add(cmd + sub + " ")


add("")
start = readme.index("```text\n$ ndcomp --help")
end = readme.index("\n## ", start)
readme = readme[:start] + "\n\n".join(blocks) + "\n" + readme[end:]
open("README.md", "w").write(readme)
