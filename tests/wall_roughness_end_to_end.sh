#!/usr/bin/env bash
# End to end, wall-roughness study of the SI (Fig. S4) and its lubricated runs (Fig. S3): the
# shearjam command runs a tiny scene with ellipse walls and flowing discs, and with disc walls and
# flowing ellipses, drag-only and with hydrodynamics = lubrication as the only added key; every
# run writes its outputs without NaN, and the lubricated run records its variant.
set -uo pipefail
app=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

tiny=(--set particles=16 --set phi=0.8 --set stiffness=100 --set shear_rate=0.05
      --set preparation_strain=0.5 --set strain_before_reversal=0.6
      --set strain_after_reversal=0.4 --set output_every=0.05 --set snapshot_every=0.5
      --set realizations=1 --set threads=1 --set figures=false --set preparation_max_strain=60)

run_case() {
  local name=$1
  shift
  "$app" run "${tiny[@]}" "$@" --output "$work/$name" --quiet || fail "$name: the run failed"
  for f in scene.ini meta.json summary.csv; do
    [ -s "$work/$name/$f" ] || fail "$name: missing $f"
  done
  for f in timeseries.csv preparation.csv snapshots.xyz summary.json; do
    [ -s "$work/$name/realization_000/$f" ] || fail "$name: missing realization_000/$f"
  done
  grep -qi nan "$work/$name/realization_000/timeseries.csv" && fail "$name: NaN in the time series"
  [ "$(wc -l < "$work/$name/realization_000/timeseries.csv")" -gt 5 ] || fail "$name: too few rows"
  return 0
}

run_case disc_in_ellipse_walls --set shape=disc --set aspect_ratio=1 --set wall_shape=ellipse \
  --set wall_aspect_ratio=2
grep -q '^wall_shape = ellipse$' "$work/disc_in_ellipse_walls/scene.ini" || fail "wall_shape lost"
run_case ellipse_in_disc_walls --set shape=ellipse --set aspect_ratio=2 --set wall_shape=disc \
  --set phi=0.77
grep -q '^wall_shape = disc$' "$work/ellipse_in_disc_walls/scene.ini" || fail "wall_shape lost"

# hydrodynamics = lubrication is a one-key change of the same scenes
run_case lub_disc_in_ellipse_walls --set shape=disc --set aspect_ratio=1 --set wall_shape=ellipse \
  --set wall_aspect_ratio=2 --set hydrodynamics=lubrication
run_case lub_ellipse_in_disc_walls --set shape=ellipse --set aspect_ratio=2 --set wall_shape=disc \
  --set phi=0.77 --set hydrodynamics=lubrication
grep -q 'lubrication' "$work/lub_disc_in_ellipse_walls/meta.json" \
  || fail "meta.json does not name the lubricated variant"
grep -q '^stokes_number = 0.0025' "$work/lub_disc_in_ellipse_walls/scene.ini" \
  || fail "scene.ini lacks the resolved stokes_number"
# the lubricated and the drag-only runs are different dynamics
cmp -s "$work/disc_in_ellipse_walls/realization_000/timeseries.csv" \
  "$work/lub_disc_in_ellipse_walls/realization_000/timeseries.csv" \
  && fail "lubrication changed nothing"

# bad lubrication keys are rejected with exit 2, naming the key
for bad in "roughness=0" "lubrication_cutoff=-1" "stokes_number=2"; do
  out=$("$app" run "${tiny[@]}" --set hydrodynamics=lubrication --set "$bad" \
        --output "$work/bad" --quiet 2>&1)
  [ $? -eq 2 ] || fail "$bad: expected exit code 2"
  echo "$out" | grep -q "key '${bad%%=*}'" || fail "$bad: message '$out' does not name the key"
  [ -e "$work/bad" ] && fail "$bad: wrote $work/bad"
done

echo "wall roughness end to end: all checks passed"
