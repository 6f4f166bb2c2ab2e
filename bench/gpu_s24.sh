#!/usr/bin/env bash
# The twenty-fourth session's first pair of calls: the no-penetration change (c972eb8, lane 0 walks
# only the marked cells) against the tree before it (.before at cf3d079), bench_paper.py --fast:
# the four scenes after 45 steps of run-in (wet), then the statue and the pour (wet from the start).
source bench/gpu_pack.sh
NO_WARMUP=1 bash bench/gpu_session.sh pytest test/test_sph.py -k penetration >"$OUT/s24_tests.log" 2>&1  # (unpacks Warp)
pack
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
BENCH_TIMEOUT=170 STEPS=10 before_after s24_wet 45 heater_behind_object,icicle,ice_spike,large_melt
BENCH_TIMEOUT=70 STEPS=5 before_after s24_statue_pour 3 statue_in_hot_water,pour_into_glass
