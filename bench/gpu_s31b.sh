#!/usr/bin/env bash
# The thirty-first session's second GPU script: the water's elementwise passes over its list.
#   bash bench/gpu_s31b.sh trees S:R,...  unpack (once a machine); for each scene S, bench_paper.py --fast from
#                                         .before (the code before, carried beside) and from this tree, twice
#                                         in turn (before, after, before, after): STEPS (10) timed steps after R
#   bash bench/gpu_s31b.sh tests          the contact, graph and water tests on the card
source bench/gpu_pack.sh
mode=${1:-trees}
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
unpack
if [ "$mode" = trees ]; then
  t=${FIRST_TIMEOUT:-300}
  for item in ${2//,/ }; do
    s=${item%%:*}; r=${item#*:}; [ "$r" = "$item" ] && r=${RUN_IN:-45}
    for k in 1 2; do
      for v in before after; do
        d=$PWD/.before; [ "$v" = after ] && d=$PWD
        (cd "$d" && PYTHONPATH=/tmp/site:/tmp/site2:$d timeout "$t" python3 bench/bench_paper.py --device cuda:0 --fast \
          --steps "${STEPS:-10}" --run-in "$r" --no-example-sph --scenes "$s" \
          --json "$OUT/s31b_${s}_${v}_$k.json" 2>"$OUT/s31b_${s}_${v}_${k}_err.log" | grep -v "^|---" | tail -1 | cut -c1-300)
        pack
        t=${BENCH_TIMEOUT:-130}
      done
    done
  done
else
  ICE_MELT_TEST_DEVICE=cuda:0 timeout 500 python3 -m pytest -q test/test_contact_interior.py test/test_graph.py \
    test/test_contact_stiffness.py test/test_dry_substeps.py -p no:cacheprovider >"$OUT/s31_tests.log" 2>&1
  tail -3 "$OUT/s31_tests.log"
  pack
fi
