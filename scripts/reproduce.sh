#!/usr/bin/env bash
# Reproduces the directional shear-jamming study (docs/results.md) with one command.
#
#   scripts/reproduce.sh --quick [--output DIR]   the scaled-down version docs/results.md reports:
#                                                 100 particles, 2-3 realizations per point,
#                                                 about 1.5 h on 2 cores
#   scripts/reproduce.sh [--output DIR] [sweep engine options, e.g. --engine slurm]
#                                                 the paper's scale: 900 particles, ten
#                                                 realizations, 10 + 10 strain (days of CPU:
#                                                 use a cluster, docs/sweeps.md)
#
# Each study is a `shearjam sweep` (examples/studies/reproduction/); an interrupted reproduction
# continues where it stopped when the same command is run again (finished runs are never redone,
# interrupted ones resume from their checkpoints). The analysis (scripts/analyse_reproduction.py)
# writes the tables and figures to DIR/analysis/.
set -euo pipefail
cd "$(dirname "$0")/.."
mode=full
out=""
engine_args=()
while (($#)); do
  case "$1" in
    --quick) mode=quick ;;
    --output) out="$2"; shift ;;
    -h|--help) sed -n '2,16p' "$0"; exit 0 ;;
    *) engine_args+=("$1") ;;
  esac
  shift
done
[ -n "$out" ] || out="runs/reproduce-$mode"
studies=examples/studies/reproduction
if [ "$mode" = quick ]; then
  list=(alpha3 alpha3_explicit alpha204 alpha1 walls_disc walls_ellipse)
else
  list=(alpha3 alpha1 alpha204 walls_disc walls_ellipse lubrication)
fi

scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DSHEARJAM_BUILD_TESTS=OFF -DSHEARJAM_BUILD_BENCH=OFF >/dev/null
cmake --build build -j"$(nproc)" --target shearjam_app
mkdir -p "$out"

dirs=()
for s in "${list[@]}"; do
  dirs+=("$out/$s")
  if [ "$mode" = quick ]; then
    # one run at a time per study, the studies side by side: the dense (slow) points start first
    build/shearjam sweep --config "$studies/${mode}_$s.ini" --output "$out/$s" --jobs 1 \
      "${engine_args[@]}" > "$out/$s.log" 2>&1 &
    if (( $(jobs -rp | wc -l) >= $(nproc) )); then wait -n || true; fi
  else
    build/shearjam sweep --config "$studies/${mode}_$s.ini" --output "$out/$s" "${engine_args[@]}"
  fi
done
wait
for d in "${dirs[@]}"; do build/shearjam collect "$d" || true; done
mkdir -p "$out/analysis"
/usr/bin/python3 scripts/analyse_reproduction.py "$out/analysis" "${dirs[@]}" | tee "$out/analysis/tables.md"
echo "reproduction: tables and figures in $out/analysis/"
