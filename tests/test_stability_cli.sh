#!/usr/bin/env bash
# Stability refusals through the case binaries (issue 8): overlaps that the coordinates cannot
# resolve and steps beyond the scene's bound are refused before the run with one line naming
# the option, exit status 2, the output folder untouched; --allow-large-dt runs with one warning.
set -u
bin=$1
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
fail=0

expect_refusal() {  # expected-message-regex binary args...
  local msg=$1; shift
  mkdir -p "$dir/out"
  echo '{"sentinel": true}' > "$dir/out/summary.json"
  timeout 60 "$bin/$1" "${@:2}" --out "$dir/out" > "$dir/stdout" 2> "$dir/stderr"
  local rc=$?
  if [ "$rc" -ne 2 ]; then echo "FAIL: $* exited $rc, expected 2"; fail=1; fi
  if [ "$(wc -l < "$dir/stderr")" -ne 1 ]; then echo "FAIL: $* printed more than one line:"; cat "$dir/stderr"; fail=1; fi
  if ! grep -qE -- "^error: $msg" "$dir/stderr"; then echo "FAIL: $*: expected '$msg', got: $(cat "$dir/stderr")"; fail=1; fi
  if [ "$(cat "$dir/out/summary.json")" != '{"sentinel": true}' ] || [ "$(ls "$dir/out")" != summary.json ]; then
    echo "FAIL: $* touched the output"; fail=1
  fi
  rm -rf "$dir/out"
}

# Round-off: at 1e-12 m/s the overlap is 18 ulps of R = 5 mm (it used to give e_n = 0.896 silently)
expect_refusal '--speed = 1e-12 is out of range: allowed speed >= 1.37149e-08 m/s at --t-c 0.0001 \(overlaps' collision-viscoelastic --speed 1e-12 --mu 0
expect_refusal '--speed = 1e-12 is out of range: allowed speed >= 4.57162e-09 m/s at --t-c 0.0001 \(overlaps ~speed t_c/pi' collision-walton --speed 1e-12 --wall
expect_refusal '--t-c = 1e-20 is out of range: allowed t_c >= ' collision-pournin --t-c 1e-20
expect_refusal '--t-c = 1e-20 is out of range: allowed t_c >= ' column-pournin --t-c 1e-20
expect_refusal '--v0 = -1e-12 is out of range: allowed v0 <= ' column-viscoelastic --v0 -1e-12
# The column's bound: 2 contacts per bead. t_c/dt = 14 passes a single contact's omega dt <= 0.3
# (t_c/dt >= 10.5) but not the chain's (t_c/dt >= 14.8).
expect_refusal "--dt = 7.142857143e-06 is out of range: allowed 0 < dt <= .* s \(omega dt <= 0.3 on the stiffest branch of a grain's 2 contacts" column-walton --e-n 1 --dt 7.142857142857143e-06
# ... and --allow-large-dt runs it with one warning line
mkdir -p "$dir"
if ! "$bin/column-walton" --e-n 1 --dt 7.142857142857143e-06 --allow-large-dt --out "$dir/large" > /dev/null 2> "$dir/stderr" ||
   [ "$(wc -l < "$dir/stderr")" -ne 1 ] || ! grep -q "^warning: --dt = 7.14286e-06 is 1.0" "$dir/stderr"; then
  echo "FAIL: column-walton --allow-large-dt: $(cat "$dir/stderr")"; fail=1
fi
# A just-resolved speed runs and restitutes the target to 2e-5.
if ! "$bin/collision-viscoelastic" --speed 1.4e-8 --mu 0 --out "$dir/slow" > "$dir/stdout" 2> "$dir/stderr" ||
   ! grep -q '^e_n = 0.8999' "$dir/stdout"; then
  echo "FAIL: collision-viscoelastic --speed 1.4e-8: $(cat "$dir/stdout" "$dir/stderr")"; fail=1
fi
[ $fail -eq 0 ] && echo "all stability refusals as expected"
exit $fail
