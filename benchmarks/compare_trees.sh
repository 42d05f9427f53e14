#!/usr/bin/env bash
# Before/after speed of the DEM step in one call: checkouts ("trees") alternating, each run a fresh
# process of benchmarks.dem_speed at N = 1e5, one thread, elastic, fracture-capable (--fracture) and
# fracture-capable with every pair tested (--fracture-test every); each skipped for trees whose
# dem_speed has no such option. The shared machine's speed drifts by up to
# 1.5x within an hour: compare within a round only.
#   usage: benchmarks/compare_trees.sh ROUNDS TREE [TREE ...]   (e.g. a `git worktree` of the base)
#   env:   PY (python, default python3), SIZE (default 1e5), REPEATS (default 3)
set -euo pipefail
rounds=$1; shift
PY=${PY:-python3}
for r in $(seq 1 "$rounds"); do
  for tree in "$@"; do
    for f in "" "--fracture" "--fracture --fracture-test every"; do
      need=""; tag=elastic
      [ -n "$f" ] && need=--fracture && tag=fracture
      [[ $f == *every ]] && need=--fracture-test && tag=fracture-every
      if [ -n "$need" ] && ! grep -q -- "$need" "$tree/benchmarks/dem_speed.py"; then continue; fi
      (cd "$tree" && PYTHONPATH="$tree" NUMBA_NUM_THREADS=1 "$PY" -m benchmarks.dem_speed --sizes "${SIZE:-1e5}" \
        --threads 1 --repeats "${REPEATS:-3}" $f | tail -1 | sed "s|^|round $r $tag $tree |")
    done
  done
done
