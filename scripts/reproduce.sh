#!/usr/bin/env bash
# Reproduces the directional shear-jamming study (docs/results.md) with one command.
#
#   scripts/reproduce.sh --quick [--output DIR]   the scaled-down version docs/results.md reports:
#                                                 100 particles, 2-4 realizations per point,
#                                                 under an hour on 2 cores (docs/results.md)
#   scripts/reproduce.sh --quick --lubrication    adds Fig. S3 at the quick scale (lubrication
#                                                 on, one J, 3 realizations: about an hour of
#                                                 CPU more, docs/results.md)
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
lubrication=0
out=""
engine_args=()
while (($#)); do
  case "$1" in
    --quick) mode=quick ;;
    --lubrication) lubrication=1 ;;
    --output) out="$2"; shift ;;
    -h|--help) sed -n '2,13p' "$0"; exit 0 ;;
    *) engine_args+=("$1") ;;
  esac
  shift
done
[ -n "$out" ] || out="runs/reproduce-$mode"
studies=examples/studies/reproduction
if [ "$mode" = quick ]; then
  list=(alpha3 alpha3_explicit alpha204 alpha1 walls_disc walls_ellipse)
  # the lubricated study is the slowest: first, so that it does not run alone at the end
  [ "$lubrication" = 1 ] && list=(lubrication "${list[@]}")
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
