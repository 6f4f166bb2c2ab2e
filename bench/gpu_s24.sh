#!/usr/bin/env bash
# The twenty-fourth session's first pair of calls, wet states (45 steps of run-in):
# 1. bench_ab.py heat_row_width: heat's pair rows of pair_slots (24) against rows of 16, one run of
#    the spike and of the heater each (the spike's frozen drops overflowed rows of 16);
# 2. before_after: this tree (the no-penetration change c972eb8 and the wider rows) against
#    .before at cf3d079, bench_paper.py --fast on the four scenes that start dry.
source bench/gpu_pack.sh
NO_WARMUP=1 bash bench/gpu_session.sh pytest test/test_sph.py -k penetration >"$OUT/s24_tests.log" 2>&1  # (unpacks Warp)
pack
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
RUN_IN=45 BENCH_TIMEOUT=200 ab s24 heat_row_width ice_spike,heater_behind_object
BENCH_TIMEOUT=150 STEPS=8 before_after s24_wet 45 heater_behind_object,icicle,ice_spike,large_melt
