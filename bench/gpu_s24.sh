#!/usr/bin/env bash
# The twenty-fourth session's second call (after the one that copies .devwarp/a): bench_ab.py on
# one run of each scene, after 45 steps of run-in (wet states):
# 1. heat_row_width: heat's pair rows of pair_slots (24) against rows of 16, the spike and the heater
#    (the spike's frozen drops overflowed rows of 16);
# 2. lane_blocks: the water's listed passes over 16, 32 and 64 one-warp blocks a multiprocessor,
#    the heater and the icicle.
source bench/gpu_pack.sh
NO_WARMUP=1 bash bench/gpu_session.sh pytest test/test_sph.py -k penetration >"$OUT/s24_tests.log" 2>&1  # (unpacks Warp)
pack
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
RUN_IN=45 BENCH_TIMEOUT=230 ab s24 heat_row_width ice_spike,heater_behind_object
RUN_IN=45 BENCH_TIMEOUT=300 ab s24 lane_blocks heater_behind_object,icicle
