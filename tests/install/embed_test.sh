#!/usr/bin/env bash
# Installs the build into a temporary prefix, builds examples/embed against the installed
# package (find_package(ndcomp), ndcomp::ndcomp) with the same compiler and build type, runs
# it on the S-path and checks that the installed ndcomp reads the corrected program back.
# Usage: embed_test.sh BUILD_DIR SOURCE_DIR CXX_COMPILER BUILD_TYPE
set -euo pipefail
build=$1 source=$2 cxx=$3 type=$4
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cmake --install "$build" --prefix "$work/prefix" >/dev/null
cmake -S "$source/examples/embed" -B "$work/embed" -G Ninja -DCMAKE_PREFIX_PATH="$work/prefix" \
  -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_BUILD_TYPE="$type" >/dev/null
cmake --build "$work/embed" >/dev/null
line=$("$work/embed/post_compensate" "$source/examples/s-path.nc" "$work/corrected.nc")
echo "$line"
# The figures: ND MAX before -> after, cut by more than 90 %.
python3 - "$line" <<'PY'
import re, sys
before, after = map(float, re.search(r"ND MAX ([0-9.e-]+) -> ([0-9.e-]+) mm", sys.argv[1]).groups())
sys.exit(0 if after < 0.1 * before else f"not corrected: {before} -> {after}")
PY
head -2 "$work/corrected.nc" | grep -q "(corrected by post_compensate)"
"$work/prefix/bin/ndcomp" check "$work/corrected.nc" >/dev/null
