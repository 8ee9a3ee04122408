#!/usr/bin/env bash
# Builds shearjam and runs the main job on its embedded default scene (the README's main command).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DSHEARJAM_BUILD_TESTS=OFF -DSHEARJAM_BUILD_BENCH=OFF >/dev/null
cmake --build build -j"$(nproc)" --target shearjam_app
exec build/shearjam run "$@"
