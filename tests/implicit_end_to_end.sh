#!/usr/bin/env bash
# End to end (issue 8): `integrator = implicit_euler` runs the reversal protocol on a tiny ellipse
# scene and a tiny disc scene, writes every output without NaN, is documented in
# `shearjam run --help`, is refused with lubrication, integrator = auto picks it at k/P >= 1e3,
# and a run killed after a checkpoint and resumed gives the uninterrupted run's outputs bit for bit
# (the checkpoint carries the stepper's memory: predictor, contact set, last rate).
set -uo pipefail
app=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

help=$("$app" run --help) || fail "run --help failed"
echo "$help" | grep -q "implicit_euler" || fail "run --help does not document implicit_euler"
echo "$help" | grep -q "auto (implicit_euler" || fail "run --help does not document auto"

tiny=(--set particles=16 --set phi=0.8 --set box_aspect=2 --set stiffness=1000
      --set shear_rate=0.05 --set integrator=implicit_euler --set preparation_strain=0.5
      --set strain_before_reversal=1 --set strain_after_reversal=0.6 --set output_every=0.05
      --set snapshot_every=0.5 --set realizations=1 --set threads=1 --set figures=false
      --set preparation_max_strain=30)
for shape in ellipse disc; do
  ar=2
  [ "$shape" = disc ] && ar=1
  out="$work/$shape"
  "$app" run "${tiny[@]}" --set shape=$shape --set aspect_ratio=$ar --output "$out" --quiet \
    || fail "the tiny $shape run with implicit_euler failed: $(cat "$out"/realization_000/error.txt 2>/dev/null)"
  for f in timeseries.csv preparation.csv summary.json; do
    [ -s "$out/realization_000/$f" ] || fail "$shape: missing realization_000/$f"
  done
  grep -qi nan "$out/realization_000/timeseries.csv" && fail "$shape: NaN in the time series"
  grep -q '^integrator = implicit_euler$' "$out/scene.ini" || fail "$shape: scene.ini integrator"
  grep -q 'ImplicitEuler\|implicit_euler' "$out/meta.json" || fail "$shape: meta.json variant"
  rows=$(wc -l < "$out/realization_000/timeseries.csv")
  [ "$rows" -gt 10 ] || fail "$shape: only $rows time-series lines"
  # The stepper's counters in meta.json: every step taken was accepted once, and each accepted
  # step needed at least one right-hand-side evaluation and one factorisation.
  /usr/bin/python3 - "$out/meta.json" <<'PY' || fail "$shape: meta.json stepper counters"
import json, sys
r = json.load(open(sys.argv[1]))["realizations"][0]
c = r["stepper"]
assert c["accepted"] == r["steps"] > 0, (c["accepted"], r["steps"])
assert c["evaluations"] >= c["accepted"] and c["factorisations"] >= 1, c
assert c["patterns"] >= 1 and c["patterns"] <= c["factorisations"], c
PY
done

# Killed (SIGKILL) after its first checkpoint and resumed: the same outputs, bit for bit.
# sigma = 0.5 P keeps the forward phase flowing (at the prepared state's sigma this tiny packing
# arrests at once, and an arrested state continues identically with or without the memory).
# A forward phase of 16 strain (about 1.2 s of a 2026 EPYC core; with 4 strain such a core
# finished the run before the kill below), so that the kill lands inside it on a fast machine.
long=("${tiny[@]}" --set shape=ellipse --set aspect_ratio=2 --set checkpoint_every=0.2
      --set sigma=0.5 --set strain_before_reversal=16)
"$app" run "${long[@]}" --output "$work/whole" --quiet || fail "uninterrupted implicit run"
"$app" run "${long[@]}" --output "$work/killed" --quiet &
pid=$!
# Killed inside the forward phase (a checkpoint is written on its first row), where the stepper
# memory matters: the preparation's steering restarts the stepper at every interval anyway.
ts="$work/killed/realization_000/timeseries.csv"
ck="$work/killed/realization_000/checkpoint.bin"
for _ in $(seq 1 3000); do
  [ -f "$ts" ] && [ "$(wc -l < "$ts")" -ge 4 ] && break
  sleep 0.01
done
# then just past the next timed checkpoint (every 0.2 s), later in the phase: killed as soon as
# the checkpoint file changes (a fixed sleep lets a fast machine finish the run first)
first=$(date -r "$ck" +%s%N 2>/dev/null || echo none)
for _ in $(seq 1 300); do
  [ "$(date -r "$ck" +%s%N 2>/dev/null || echo none)" != "$first" ] && break
  sleep 0.01
done
kill -KILL $pid 2>/dev/null
wait $pid 2>/dev/null
[ -f "$work/killed/realization_000/checkpoint.bin" ] || fail "no checkpoint to resume from"
[ -f "$work/killed/realization_000/summary.json" ] \
  && fail "the run finished before it was killed: the resume check would prove nothing"
"$app" run --resume "$work/killed" --quiet || fail "resume of the implicit run failed"
# checkpoint.bin (written at the end too) holds the final state in binary: bit for bit.
for f in timeseries.csv preparation.csv snapshots.xyz checkpoint.bin; do
  cmp "$work/killed/realization_000/$f" "$work/whole/realization_000/$f" \
    || fail "resumed implicit run: $f differs from the uninterrupted run's"
done

# integrator = auto picks implicit Euler at k/P >= 1e3 and explicit Euler below.
"$app" run "${tiny[@]}" --set integrator=auto --output "$work/auto" --quiet || fail "auto run"
grep -q 'rough_walls<ellipse>, implicit_euler>' "$work/auto/meta.json" \
  || fail "auto at k/P = 1e3 did not choose implicit_euler: $(grep variant "$work/auto/meta.json")"
"$app" run "${tiny[@]}" --set integrator=auto --set stiffness=100 --output "$work/auto2" --quiet \
  || fail "auto run at k/P = 100"
grep -q 'rough_walls<ellipse>, euler>' "$work/auto2/meta.json" \
  || fail "auto at k/P = 100 did not choose euler: $(grep variant "$work/auto2/meta.json")"

out=$("$app" run "${tiny[@]}" --set hydrodynamics=lubrication --output "$work/bad" --quiet 2>&1)
[ $? -eq 2 ] || fail "implicit_euler with lubrication must be refused (exit 2)"
echo "$out" | grep -q "key 'integrator'" || fail "the refusal does not name the key: $out"

echo "implicit end to end: all checks passed"
