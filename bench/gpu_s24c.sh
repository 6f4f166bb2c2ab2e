#!/usr/bin/env bash
# The twenty-fourth session's one measurement call (its device time mostly spent on starts that
# found no machine): bench_paper.py --fast after 45 steps of run-in (wet states), the heater and
# the icicle, from .before at cf3d079 and from this tree (the no-penetration change, the wider
# heat rows, the water's forces on boundaries as reactions of its own pairs, no-penetration over
# the rows), on one card.
source bench/gpu_pack.sh
NO_WARMUP=1 bash bench/gpu_session.sh pytest test/test_sph.py -k separate_pass >"$OUT/s24c_tests.log" 2>&1  # (unpacks Warp)
pack
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
BENCH_TIMEOUT="${BENCH_TIMEOUT:-130}" STEPS="${STEPS:-5}" trees s24_wet 45 heater_behind_object,icicle before after
