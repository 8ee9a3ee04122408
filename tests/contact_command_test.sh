#!/usr/bin/env bash
# `shearjam contact --batch`: one JSON object per input line with the documented keys, analytic
# values for simple pairs, null radius on a flat flank, and errors that name the line.
set -uo pipefail
app=$1
fail() { echo "FAIL: $*"; exit 1; }
py=/usr/bin/python3
[ -x $py ] || py=python3

out=$(printf '%s\n' \
  "# comment lines and blank lines are skipped" "" \
  "disc 1 1 0 0 0 disc 1 1 0.8 0 0" \
  "ellipse 3 1 0 0 0 disc 1 1 0 1.5 0" \
  "spherocylinder 3 1 0 0 0 spherocylinder 3 1 0 0.9 0" \
  "disc 1 1 0 0 0 ellipse 2 1 5 0 1.5707963267948966" | "$app" contact --batch) \
  || fail "valid input was rejected"
[ "$(echo "$out" | wc -l)" -eq 4 ] || fail "expected 4 JSON lines, got: $out"
echo "$out" | $py -c '
import json, math, sys
rows = [json.loads(l) for l in sys.stdin]
keys = ["signed_distance", "normal", "contact_point", "point_i", "point_j",
        "radius_of_curvature_i", "radius_of_curvature_j"]
for r in rows:
    assert list(r.keys()) == keys, r.keys()
dd, ed, ss, de = rows
# two unit discs 0.8 apart: overlap 0.2 along +x, contact point midway
assert abs(dd["signed_distance"] + 0.2) < 1e-15, dd
assert dd["normal"] == [1.0, 0.0] and abs(dd["contact_point"][0] - 0.4) < 1e-15
assert dd["radius_of_curvature_i"] == 0.5
# ellipse (semi-axes 1.5, 0.5) and a disc above it: gap 1.5 - 0.5 - 0.5 = 0.5 along +y
assert abs(ed["signed_distance"] - 0.5) < 1e-12 and abs(ed["normal"][1] - 1) < 1e-12, ed
assert abs(ed["radius_of_curvature_i"] - 1.5**2 / 0.5) < 1e-9, ed   # a^2/b at the flank
# parallel stadiums 0.9 apart, width 1: overlap 0.1, flat flanks have no finite radius
assert abs(ss["signed_distance"] + 0.1) < 1e-12, ss
assert ss["radius_of_curvature_i"] is None and ss["radius_of_curvature_j"] is None, ss
# disc and an upright ellipse (semi-axes 1, 0.5) 5 apart in x: gap 5 - 0.5 - 0.5 = 4
assert abs(de["signed_distance"] - 4.0) < 1e-12, de
print("json checks passed")
' || fail "JSON content is wrong"

expect_error() {
  local input=$1 pattern=$2
  err=$(printf '%s\n' "$input" | "$app" contact --batch 2>&1 >/dev/null)
  rc=$?
  [ $rc -ne 0 ] || fail "'$input' was accepted"
  echo "$err" | grep -q -- "$pattern" || fail "message '$err' lacks '$pattern'"
}
expect_error $'disc 1 1 0 0 0 disc 1 1 1 0 0\ndisc 1 1 0 0' "line 2"
expect_error "cube 1 1 0 0 0 disc 1 1 1 0 0" "unknown SHAPE 'cube'"
expect_error "disc 1 2 0 0 0 disc 1 1 1 0 0" "a disc needs A = B"
expect_error "ellipse 1 2 0 0 0 disc 1 1 1 0 0" "must not exceed"
expect_error "disc 1 1 0 0 0 disc 1 1 nan 0 0" "line 1"
expect_error "disc 1 1 0 0 0 disc 1 1 1 0 0 extra" "unexpected text"
"$app" contact --help | grep -q "signed_distance" || fail "--help lacks the output keys"
echo "contact command: all checks passed"
