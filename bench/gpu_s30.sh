#!/usr/bin/env bash
# The thirtieth session's GPU calls (after a first call that copied .devwarp/a to /tmp/devwarp/a):
#   bash bench/gpu_s30.sh ab S:R,...  unpack (once a machine); for each scene S, bench_paper.py --fast (heat on the
#                                     CFL's interval, solver.heat_interval=cfl) and --fast with heat_interval=contacts,
#                                     one after the other in this call: STEPS (10) timed steps after R (RUN_IN, 45)
#   bash bench/gpu_s30.sh tests       the heat-interval and graph tests on the card
source bench/gpu_pack.sh
mode=${1:-ab}
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
unpack
if [ "$mode" = ab ]; then
  ab_scenes s30 set:solver.heat_interval cfl,contacts "$2"
else
  ICE_MELT_TEST_DEVICE=cuda:0 timeout 300 python3 -m pytest -q -x test/test_heat_interval.py test/test_graph.py -p no:cacheprovider \
    >"$OUT/s30_tests.log" 2>&1
  tail -3 "$OUT/s30_tests.log"
  pack
fi
