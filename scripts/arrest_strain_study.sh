#!/usr/bin/env bash
# Strain at arrest after the reversal per integrator, from one prepared state per seed
# (docs/accuracy.md, "Strain at arrest"). Scene: 100 alpha = 3 ellipses between alpha = 3 ellipse
# walls, k/P = 1e3, steady preparation (2 strain) at J = eta_f shear_rate / P = 3e-3, then 1
# strain forward at the prepared sigma, reversal, up to 2 strain reversed (the quick reproduction's
# J = 3e-3 point, examples/studies/reproduction/quick_alpha3.ini, with one reversal).
#
# The preparation is run once per seed with implicit Euler and stopped at its first checkpoint,
# which the run writes when H is locked (checkpoint_every = 1e7 s: no earlier one). Every setting
# then continues that same checkpoint with `shearjam run --resume` after its scene.ini was given
# another integrator: the prepared state, sigma and the forward phase's start are the same for all.
#
# Usage: scripts/arrest_strain_study.sh APP OUTDIR SEED... [-- SETTING...]
#   SETTING: ref (Dormand-Prince 1e-7 <b>), euler02 (0.2 t_c), euler04, euler01, implicit
#   (implicit Euler, tolerance 1e-6 <b>), implicit_tol4 (tolerance 1e-4 <b>), dopri4 (1e-4 <b>).
# Writes OUTDIR/results.csv: seed,setting,verdict,arrest_strain,cpu_s,steps,dt_over_tc.
set -uo pipefail
app=$1
out=$2
shift 2
seeds=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do
  seeds+=("$1")
  shift
done
[ "${1:-}" = "--" ] && shift
settings=("$@")
[ ${#settings[@]} -eq 0 ] && settings=(euler02 euler04 implicit implicit_tol4 ref)
mkdir -p "$out"
[ -f "$out/results.csv" ] || echo "seed,setting,verdict,arrest_strain,cpu_s,steps,dt_over_tc" \
  >"$out/results.csv"

scene=(--set shape=ellipse --set wall_shape=same --set aspect_ratio=3 --set particles=100
       --set phi=0.86 --set stiffness=1000 --set control=stress --set sigma=auto
       --set preparation=steady --set preparation_strain=2 --set shear_rate=0.003
       --set strain_before_reversal=1 --set strain_after_reversal=2 --set reversals=1
       --set snapshot_every=0.5 --set figures=false --set realizations=1 --set threads=1
       --set checkpoint_every=1e7)

# next_dt of a checkpoint: the double just before the state vector's length (3 n + 2 = 302).
next_dt() {
  /usr/bin/python3 - "$1" <<'EOF'
import struct, sys
b = open(sys.argv[1], "rb").read()
k = b.find(struct.pack("<Q", 302), 8)
print(repr(struct.unpack("<d", b[k - 8:k])[0]))
EOF
}

for seed in "${seeds[@]}"; do
  prep=$out/prep-$seed
  if [ ! -f "$prep/saved/checkpoint.bin" ]; then
    rm -rf "$prep"
    nice "$app" run "${scene[@]}" --set seed="$seed" --set integrator=implicit_euler \
      --output "$prep" --quiet &
    pid=$!
    while [ ! -f "$prep/realization_000/checkpoint.bin" ] && kill -0 $pid 2>/dev/null; do
      sleep 0.02
    done
    mkdir -p "$prep/saved"
    cp "$prep/realization_000/"{checkpoint.bin,timeseries.csv,preparation.csv,snapshots.xyz} \
      "$prep/saved/"
    kill -KILL $pid 2>/dev/null
    wait $pid 2>/dev/null
  fi
  tc=""
  if [ -f "$out/s$seed-euler02/summary.csv" ]; then
    tc=$(/usr/bin/python3 -c "print(repr($(next_dt "$out/s$seed-euler02/realization_000/checkpoint.bin") / 0.2))")
  fi
  for setting in "${settings[@]}"; do
    run=$out/s$seed-$setting
    [ -f "$run/summary.csv" ] && continue
    case $setting in
      ref) keys=(integrator=runge_kutta_dopri5 tolerance=1e-07) ;;
      dopri4) keys=(integrator=runge_kutta_dopri5 tolerance=0.0001) ;;
      euler02) keys=(integrator=euler) ;;
      euler04 | euler01)
        [ -n "$tc" ] || { echo "$setting needs euler02 first"; continue; }
        f=0.${setting#euler0}
        keys=(integrator=euler "dt=$(/usr/bin/python3 -c "print(repr($f * $tc))")") ;;
      implicit) keys=(integrator=implicit_euler tolerance=9.9999999999999995e-07) ;;
      implicit_tol4) keys=(integrator=implicit_euler tolerance=0.0001) ;;
      *) echo "unknown setting $setting"; continue ;;
    esac
    rm -rf "$run"
    mkdir -p "$run/realization_000"
    cp "$prep/saved/"* "$run/realization_000/"
    cp "$prep/scene.ini" "$run/scene.ini"
    for kv in "${keys[@]}"; do
      sed -i "s/^${kv%%=*} = .*/${kv%%=*} = ${kv#*=}/" "$run/scene.ini"
    done
    nice "$app" run --resume "$run" --quiet || echo "$setting seed $seed: exit $?"
    cpu=$(/usr/bin/python3 -c "import json; print(json.load(open('$run/meta.json'))['cpu_seconds'])")
    steps=$(/usr/bin/python3 -c "import json; print(json.load(open('$run/meta.json'))['realizations'][0]['steps'])")
    row=$(sed -n 2p "$run/summary.csv")
    verdict=$(echo "$row" | cut -d, -f3)
    strain=$(echo "$row" | cut -d, -f5)
    ratio=""
    if [ "$setting" = euler02 ]; then
      tc=$(/usr/bin/python3 -c "print(repr($(next_dt "$run/realization_000/checkpoint.bin") / 0.2))")
      ratio=0.2
    fi
    case $setting in euler04) ratio=0.4 ;; euler01) ratio=0.1 ;; esac
    echo "$seed,$setting,$verdict,$strain,$cpu,$steps,$ratio" >>"$out/results.csv"
  done
done
cat "$out/results.csv"
