#!/usr/bin/env bash
# End to end: the shearjam command on a tiny scene writes every output, a run killed mid-way and
# resumed gives the same time series as an uninterrupted run (bit-identical with a fixed-step
# integrator), bad input (a time step above the explicit limit included) is rejected with exit
# code 2 and nothing written, a NaN mid-run stops the run with its last checkpoint intact, and an
# overlap deeper than half a width stops it with the pair, the time and the reason.
set -uo pipefail
app=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

tiny=(--set particles=16 --set aspect_ratio=2 --set phi=0.8 --set box_aspect=2 --set stiffness=100
      --set shear_rate=0.05 --set integrator=euler --set preparation_strain=0.5
      --set strain_before_reversal=1 --set strain_after_reversal=0.6 --set output_every=0.05
      --set snapshot_every=0.5 --set realizations=2 --set threads=2 --set figures=false
      --set preparation_max_strain=30)

# 1. A complete run writes every output.
"$app" run "${tiny[@]}" --output "$work/a" --quiet || fail "the tiny run failed"
for f in scene.ini meta.json summary.csv; do [ -s "$work/a/$f" ] || fail "missing $f"; done
for r in 000 001; do
  for f in timeseries.csv preparation.csv snapshots.xyz summary.json checkpoint.bin; do
    [ -s "$work/a/realization_$r/$f" ] || fail "missing realization_$r/$f"
  done
done
[ "$(wc -l < "$work/a/summary.csv")" -eq 3 ] || fail "summary.csv should have a header and 2 rows"
grep -qi nan "$work/a/realization_000/timeseries.csv" && fail "NaN written to the time series"
grep -q '"variant"' "$work/a/meta.json" || fail "meta.json lacks the variant"
# meta.json names the commit the binary was built from (made at build time, not at configure
# time): the source tree's HEAD, whatever was committed after the build directory was configured.
src=$(cd "$(dirname "$0")/.." && pwd)
if head=$(git -C "$src" rev-parse --short HEAD 2>/dev/null); then
  grep -q "\"git_revision\": \"$head" "$work/a/meta.json" \
    || fail "meta.json's git_revision is not HEAD ($head): $(grep git_revision "$work/a/meta.json")"
fi
grep -q '^phi = 0.80000000000000004$' "$work/a/scene.ini" || fail "scene.ini lacks resolved phi"
grep -q '^integrator = euler$' "$work/a/scene.ini" || fail "scene.ini lacks the integrator"

# 2. Killed (SIGKILL, no clean-up) and resumed: the same time series, bit for bit.
"$app" run "${tiny[@]}" --set checkpoint_every=0.2 --set realizations=1 --output "$work/b" \
  --quiet &
pid=$!
sleep 1.5
kill -KILL $pid 2>/dev/null
wait $pid 2>/dev/null
[ -f "$work/b/realization_000/checkpoint.bin" ] || fail "no checkpoint after 1.5 s"
"$app" run --resume "$work/b" --quiet || fail "resume failed"
"$app" run "${tiny[@]}" --set realizations=1 --output "$work/c" --quiet || fail "reference run"
cmp "$work/b/realization_000/timeseries.csv" "$work/c/realization_000/timeseries.csv" \
  || fail "resumed time series differs from the uninterrupted one"
cmp "$work/b/realization_000/snapshots.xyz" "$work/c/realization_000/snapshots.xyz" \
  || fail "resumed snapshots differ from the uninterrupted ones"

# 3. SIGTERM writes a checkpoint and exits cleanly; the resumed run finishes.
"$app" run "${tiny[@]}" --set realizations=1 --output "$work/d" --quiet &
pid=$!
sleep 1
kill -TERM $pid
wait $pid
rc=$?
[ $rc -eq 130 ] || [ $rc -eq 0 ] || fail "SIGTERM exit code $rc (expected 130, or 0 if it had finished)"
"$app" run --resume "$work/d" --quiet || fail "resume after SIGTERM failed"
cmp "$work/d/realization_000/timeseries.csv" "$work/c/realization_000/timeseries.csv" \
  || fail "time series after SIGTERM and resume differs"

# 4. Bad input: exit 2, one message naming the key, nothing written.
expect_rejected() {
  local what=$1 pattern=$2
  shift 2
  out=$("$app" run "$@" --output "$work/bad" --quiet 2>&1)
  rc=$?
  [ $rc -eq 2 ] || fail "$what: exit code $rc, expected 2"
  echo "$out" | grep -q -- "$pattern" || fail "$what: message '$out' does not name '$pattern'"
  [ -e "$work/bad" ] && fail "$what: wrote $work/bad"
  return 0
}
expect_rejected "unknown key" "unknown key 'partcles'" --set partcles=10
expect_rejected "out of range" "key 'phi'" --set phi=1.5
expect_rejected "negative stiffness" "key 'stiffness'" --set stiffness=-5
expect_rejected "not a number" "key 'particles'" --set particles=many
expect_rejected "bad choice" "key 'shape'" --set shape=cube
expect_rejected "too few particles" "key 'particles'" --set particles=2
expect_rejected "inconsistent" "key 'aspect_ratio'" --set shape=disc --set aspect_ratio=3
expect_rejected "not compiled" "Nearest compiled variant" --set shape=spherocylinder --set wall_shape=disc
printf 'phi = 0.85\nbogus = 1\n' > "$work/scene.ini"
expect_rejected "bad scene file" "scene.ini:2: unknown key 'bogus'" --config "$work/scene.ini"

# 4b. A time step above the explicit-Euler limit (1 t_c, t_c = min drag / k; tiny scene: k = 100,
#     t_c = 0.028 for its smallest allowed particle) is refused naming the key, the limit in units of t_c and its value.
expect_rejected "dt above the stability limit" "key 'dt' = 1 is above the stability limit" \
  "${tiny[@]}" --set dt=1
expect_rejected "dt limit in units of t_c" "allowed: 0 (automatic, 0.2 t_c) or (0, 1 t_c\] = (0, " \
  "${tiny[@]}" --set dt=1
expect_rejected "bad test option" "test-inject-nan" "${tiny[@]}" --test-inject-nan=x@1

# 5. An existing run directory is never overwritten without --force.
before=$(md5sum "$work/a/summary.csv")
out=$("$app" run "${tiny[@]}" --output "$work/a" --quiet 2>&1)
[ $? -eq 2 ] || fail "an existing directory must be refused"
[ "$(md5sum "$work/a/summary.csv")" = "$before" ] || fail "the existing run was modified"

# 6. A non-finite number mid-run stops the run where it appears and leaves the last checkpoint
#    intact. The hidden test option sets the x of particle 5 to NaN between two steps, right after
#    the forward phase's 5th row (the time of that row in the uninterrupted run c); with a
#    checkpoint due after every row, the next one would store it. Expected: a non-zero exit, the
#    error naming particle 5, that time and the quantity x; no NaN or Inf in any output; and the
#    run resumed from its checkpoint finishing with exactly the time series of run c.
t_nan=$(awk -F, 'NR == 6 && $(NF-1) == 1 { print $1 }' "$work/c/realization_000/timeseries.csv")
[ -n "$t_nan" ] || fail "run c has no 5th forward row"
"$app" run "${tiny[@]}" --set realizations=1 --set checkpoint_every=1e-9 --output "$work/e" \
  --quiet --test-inject-nan="5@$t_nan" 2>"$work/e.err"
rc=$?
[ $rc -ne 0 ] || fail "a NaN in the state must stop the run with a non-zero exit"
[ -f "$work/e/realization_000/checkpoint.bin" ] || fail "no checkpoint before the NaN"
for where in "$work/e.err" "$work/e/realization_000/error.txt"; do
  grep -q "non-finite x of particle 5 at t = " "$where" || fail "$where does not name it: $(cat "$where")"
done
t_err=$(sed -n 's/.*non-finite x of particle 5 at t = \([^ ]*\) .*/\1/p' "$work/e/realization_000/error.txt")
awk -v a="$t_err" -v b="$t_nan" 'BEGIN { exit !(a != "" && (a - b) ^ 2 <= (1e-9 * b) ^ 2) }' \
  || fail "the error's time $t_err is not that of the poisoned row ($t_nan)"
for f in timeseries.csv preparation.csv snapshots.xyz; do
  grep -qiwE 'nan|-?inf|infinity' "$work/e/realization_000/$f" && fail "non-finite number in $f"
done
grep -qiwE 'nan|-?inf|infinity' "$work/e/summary.csv" && fail "non-finite number in summary.csv"
"$app" run --resume "$work/e" --quiet || fail "resume from the checkpoint before the NaN failed"
[ -e "$work/e/realization_000/error.txt" ] && fail "error.txt of the failed attempt left behind"
cmp "$work/e/realization_000/timeseries.csv" "$work/c/realization_000/timeseries.csv" \
  || fail "the run resumed after the NaN differs from the uninterrupted one"

# 7. The overlap guard: contacts far too soft for the load (k / P = 3: overlaps of about
#    P <a> / k = 0.3 <a>, beyond half the width of the thinnest bodies) stop the run at an output
#    row with the pair, the time and the reason, exit 3, and nothing absurd written after it.
#    (A too-large dt is refused before the run, 4b; the tiny run of 1 at the automatic dt and
#    k / P = 100 is not stopped.)
out=$("$app" run "${tiny[@]}" --set realizations=1 --set stiffness=3 --output "$work/g" --quiet 2>&1)
rc=$?
[ $rc -eq 3 ] || fail "stiffness = 3: exit code $rc, expected 3 (realization failed)"
pattern="overlap of particle [0-9]* and \(wall \)\?particle [0-9]* is .* x the smaller width .* at t"
pattern="$pattern = [0-9.e+-]*: time step too large or contacts too soft"
echo "$out" | grep -q "$pattern" || fail "stiffness = 3: '$out' does not name the pair, time, reason"
grep -q "$pattern" "$work/g/realization_000/error.txt" || fail "stiffness = 3: error.txt"

echo "app end to end: all checks passed"
