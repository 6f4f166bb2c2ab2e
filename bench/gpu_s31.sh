#!/usr/bin/env bash
# The thirty-first session's GPU calls (after a first call that copied .devwarp/a to /tmp/devwarp/a):
#   bash bench/gpu_s31.sh ab S:R,...  unpack (once a machine); for each scene S, bench_paper.py --fast with the
#                                     contact candidates queried every substep (keep_contact_lists=0) and kept
#                                     (contact.ContactLists, the default), one after the other in this call:
#                                     STEPS (10) timed steps after R (RUN_IN, 45)
#   bash bench/gpu_s31.sh tests       the contact, graph and heat-interval tests on the card
source bench/gpu_pack.sh
mode=${1:-ab}
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
unpack
if [ "$mode" = ab ]; then
  # SCENE:RUN_IN,... ; the first run of a fresh machine compiles the kernels (FIRST_TIMEOUT)
  t=${FIRST_TIMEOUT:-220}
  for item in ${2//,/ }; do
    s=${item%%:*}; r=${item#*:}; [ "$r" = "$item" ] && r=${RUN_IN:-45}
    for v in 0 1; do
      timeout "$t" python3 bench/bench_paper.py --device cuda:0 --fast --steps "${STEPS:-10}" \
        --run-in "$r" --no-example-sph --scenes "$s" --switch "keep_contact_lists=$v" \
        --json "$OUT/s31_${s}_$v.json" 2>"$OUT/s31_${s}_${v}_err.log" | grep -v "^|---" | tee "$OUT/s31_${s}_$v.md"
      pack
      t=${BENCH_TIMEOUT:-130}
    done
  done
else
  ICE_MELT_TEST_DEVICE=cuda:0 timeout 400 python3 -m pytest -q test/test_contact_interior.py test/test_graph.py \
    test/test_contact_stiffness.py -p no:cacheprovider >"$OUT/s31_tests.log" 2>&1
  tail -3 "$OUT/s31_tests.log"
  pack
fi
