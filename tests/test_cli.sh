#!/usr/bin/env bash
# Bad input through the case binaries: one line "error: <option> ...", exit status 2, and the
# output folder left as it was. A good run writes no NaN.
set -u
bin=$1
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
fail=0

expect_refusal() {  # option-name binary args...
  local opt=$1; shift
  mkdir -p "$dir/out"
  echo '{"sentinel": true}' > "$dir/out/summary.json"
  "$bin/$1" "${@:2}" --out "$dir/out" > "$dir/stdout" 2> "$dir/stderr"
  local rc=$?
  local lines; lines=$(wc -l < "$dir/stderr")
  if [ "$rc" -ne 2 ]; then echo "FAIL: $* exited $rc, expected 2"; fail=1; fi
  if [ "$lines" -ne 1 ]; then echo "FAIL: $* printed $lines lines on stderr:"; cat "$dir/stderr"; fail=1; fi
  if ! grep -q -- "^error: .*$opt" "$dir/stderr"; then echo "FAIL: $* does not name $opt: $(cat "$dir/stderr")"; fail=1; fi
  if [ "$(cat "$dir/out/summary.json")" != '{"sentinel": true}' ]; then echo "FAIL: $* touched the output"; fail=1; fi
  if [ -e "$dir/out/vtk" ]; then echo "FAIL: $* created vtk output"; fail=1; rm -rf "$dir/out/vtk"; fi
}

expect_refusal --e-n      collision-viscoelastic --e-n 1.5
expect_refusal --e-n      collision-walton --e-n 0
expect_refusal --e-n      column-pournin --e-n nan
expect_refusal --e-n      column-walton --e-n abc
expect_refusal --e-t      collision-pournin --e-t -0.2
expect_refusal --t-c      column-viscoelastic --t-c -1e-4
expect_refusal --t-c      bead_on_plane-pournin --t-c 0
expect_refusal --t-c      collision-walton --t-c 1e-300
expect_refusal --mu       collision-walton --mu -0.1
expect_refusal --alpha    column-pournin --alpha 0.9
expect_refusal --alpha    bead_on_plane-pournin --e-n 0.9 --alpha 0.9 --vtk-every 10
expect_refusal --alpha-t  collision-pournin --e-t 0.5 --alpha-t 0.3
expect_refusal --alpha    column-pournin_gross --alpha 0.9
expect_refusal --alpha    bead_on_plane-pournin_gross --e-n 0.9 --alpha 0.9 --vtk-every 10
expect_refusal --alpha    collision-pournin_gross --alpha 0
expect_refusal --alpha-t  collision-pournin_gross --e-t 0.5 --alpha-t 0.3
expect_refusal --dt       collision-pournin --dt 1e-4
expect_refusal --dt       column-walton --dt -1e-7 --vtk-every 1
expect_refusal --v0       column-pournin --v0 0.2
expect_refusal --gap      column-pournin --gap -1
expect_refusal --beads    column-pournin --beads 0
expect_refusal --record   column-pournin --record 1,x
expect_refusal --record   column-pournin --record 12
expect_refusal --angle    collision-pournin --angle 90
expect_refusal --speed    collision-viscoelastic --speed 0
expect_refusal --duration bead_on_plane-walton --duration -1
expect_refusal --vtk-every column-pournin --vtk-every -3
expect_refusal bogus      collision-pournin --bogus 1
expect_refusal --integrator collision-viscoelastic --integrator rk4
expect_refusal --integrator column-walton --integrator ""
expect_refusal --touch-phase collision-walton --touch-phase 1
expect_refusal --phases   collision-pournin --phases -1
# --allow-large-dt: a step beyond the limit runs, with one warning line giving the factor.
rm -rf "$dir/large"
"$bin/collision-viscoelastic" --dt 2e-5 --allow-large-dt --out "$dir/large" > /dev/null 2> "$dir/stderr"
rc=$?
if [ $rc -ne 0 ] || ! grep -q "^warning: --dt = .* times the allowed step" "$dir/stderr" || [ "$(wc -l < "$dir/stderr")" -ne 1 ] || [ ! -s "$dir/large/summary.json" ]; then
  echo "FAIL: collision-viscoelastic --dt 2e-5 --allow-large-dt: exit $rc, $(cat "$dir/stderr")"; fail=1
fi

# Grains that would go through each other (the contact far too soft for the impact) stop the
# run with a one-line diagnosis (exit status 3) instead of printing nonsense.
for args in "--speed 1000 --angle 30" "--speed 1000" "--speed 500 --angle 60 --wall"; do
  rm -rf "$dir/through"
  "$bin/collision-walton" $args --out "$dir/through" > /dev/null 2> "$dir/stderr"
  rc=$?
  if [ $rc -ne 3 ] || ! grep -q "go through each other" "$dir/stderr" || [ "$(wc -l < "$dir/stderr")" -ne 1 ]; then
    echo "FAIL: collision-walton $args: exit $rc, $(cat "$dir/stderr")"; fail=1
  fi
  [ -e "$dir/through/summary.json" ] && { echo "FAIL: collision-walton $args wrote a summary"; fail=1; }
done

# Good runs: no NaN anywhere in their summaries.
for b in collision-viscoelastic collision-walton collision-pournin column-pournin bead_on_plane-walton \
         collision-pournin_gross column-pournin_gross bead_on_plane-pournin_gross; do
  rm -rf "$dir/good"
  if ! "$bin/$b" --out "$dir/good" > /dev/null 2> "$dir/stderr"; then echo "FAIL: $b: $(cat "$dir/stderr")"; fail=1; continue; fi
  if grep -qi nan "$dir/good/summary.json"; then echo "FAIL: $b wrote NaN"; fail=1; fi
done
# benchmark-cores --pingpong (cases/benchmark/run records it): bad CPUs get one line naming the
# option and exit status 2; on two CPUs a good run prints one finite, positive round trip.
for args in "x 1" "0 -1" "0 99999" "0 1023" "0"; do
  "$bin/benchmark-cores" --pingpong $args > "$dir/stdout" 2> "$dir/stderr"
  rc=$?
  if [ $rc -ne 2 ] || ! grep -q -- "^error: .*--pingpong" "$dir/stderr" || [ "$(wc -l < "$dir/stderr")" -ne 1 ]; then
    echo "FAIL: benchmark-cores --pingpong $args: exit $rc, $(cat "$dir/stderr")"; fail=1
  fi
done
if [ "$(nproc)" -ge 2 ]; then
  if ! "$bin/benchmark-cores" --pingpong > "$dir/stdout" 2> "$dir/stderr" ||
     ! grep -Eq '^pingpong CPU [0-9]+ <-> CPU [0-9]+: [0-9]+\.[0-9] ns per round trip' "$dir/stdout" ||
     grep -qi nan "$dir/stdout"; then
    echo "FAIL: benchmark-cores --pingpong: $(cat "$dir/stdout" "$dir/stderr")"; fail=1
  fi
fi
[ $fail -eq 0 ] && echo "all refusals clean"
exit $fail
