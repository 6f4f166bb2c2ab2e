#!/usr/bin/env bash
# The twenty-fourth session's third call: this tree (the no-penetration change c972eb8 and the wider
# heat rows) against .before at cf3d079, bench_paper.py --fast after 45 steps of run-in on the four
# scenes that start dry, then the statue and the pour (wet from the start) after 3.
source bench/gpu_pack.sh
NO_WARMUP=1 bash bench/gpu_session.sh pytest test/test_heat.py -k pairs_within >"$OUT/s24b_tests.log" 2>&1  # (unpacks Warp)
pack
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
BENCH_TIMEOUT=170 STEPS=8 before_after s24_wet 45 heater_behind_object,icicle,ice_spike,large_melt
BENCH_TIMEOUT=100 STEPS=5 before_after s24_statue_pour 3 statue_in_hot_water,pour_into_glass
