#!/usr/bin/env bash
# The whole test suite: set up, build, run every test (the unit and the acceptance tier); then
# the unit tier again under AddressSanitizer + UndefinedBehaviorSanitizer in a second build
# directory (the acceptance tier's whole-chain runs take too long there).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/bootstrap.sh build
(cd build && ctest --output-on-failure -j "$(nproc)")
# Warnings are enforced by the first build; GCC 12 gives false -Wmaybe-uninitialized under ASan.
scripts/bootstrap.sh build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DNDCOMP_SANITIZE=ON \
  -DNDCOMP_WARNINGS_AS_ERRORS=OFF
(cd build-asan && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
   ctest --output-on-failure -j "$(nproc)" -LE acceptance)
