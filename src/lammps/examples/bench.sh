#!/usr/bin/env bash
# The scaling table of src/lammps/README.md: cost per particle-step of dem/<model> and of
# LAMMPS's gran/hooke/history on the benchmark bed, 1 and 2 MPI ranks, best of three.
#   src/lammps/examples/bench.sh build/bin/lmp-dem /work/shared/bench/bed_settled_20000.data
# Prints: model grains ranks warm steps best_loop_seconds ns_per_particle_step
set -euo pipefail
lmp=$(realpath "$1"); data=$(realpath "$2"); here=$(dirname "$(realpath "$0")")
export OMP_NUM_THREADS=1 OMPI_MCA_pml=ob1 OMPI_MCA_btl=self,vader
run() {  # model nx ny ranks warm steps
  local best=""
  for k in 1 2 3; do
    local cmd=("$lmp" -in "$here/in.bench" -log none -screen none -var data "$data" -var model "$1"
               -var nx "$2" -var ny "$3" -var warm "$5" -var steps "$6")
    local out; out=$(mktemp -d)
    ( cd "$out" && if [ "$4" -gt 1 ]; then
        mpirun --allow-run-as-root --oversubscribe -np "$4" "${cmd[@]}" -log log.txt
      else "${cmd[@]}" -log log.txt; fi ) > /dev/null
    local t; t=$(grep "^Loop time" "$out/log.txt" | tail -1 | awk '{print $4}')
    rm -rf "$out"
    if [ -z "$best" ] || awk "BEGIN{exit !($t < $best)}"; then best=$t; fi
  done
  local n=$((20000 * $2 * $3))
  echo "$1 $n $4 $5 $6 $best $(awk "BEGIN{printf \"%.0f\", $best / ($n * $6) * 1e9}")"
}
for spec in "1 1 200 1000" "2 1 200 1000" "2 2 100 500" "4 4 50 100"; do
  set -- $spec
  for model in viscoelastic pournin hooke; do
    for ranks in 1 2; do
      # weak scaling: 2 x 1 (40 000 grains) only on 2 ranks, against 1 x 1 on 1 rank
      if [ "$1 $2" = "2 1" ] && [ "$ranks" = 1 ]; then continue; fi
      run "$model" "$1" "$2" "$ranks" "$3" "$4"
    done
  done
done
