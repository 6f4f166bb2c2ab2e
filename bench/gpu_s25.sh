#!/usr/bin/env bash
# The twenty-fifth session's call (after the one that copies .devwarp/a): bench_paper.py --fast on
# the heater (Fig. 8) and the icicle (Fig. 6) from three trees one after the other on one card:
# .before at cf3d079 (before the twenty-fourth session), .mid at 2c8b16c (its final code: the
# water's forces on boundaries as reactions, no-penetration over the rows, rows of 24 heat pairs)
# and this one (the artificial viscosity's substep limit, which an adaptive plan no longer
# exceeds); after 45 steps of run-in (wet states), then after 3 (the dry start) from .mid and this.
source bench/gpu_pack.sh
NO_WARMUP=1 bash bench/gpu_session.sh pytest test/test_adaptive_cfl.py -k "fling or bounds" >"$OUT/s25_tests.log" 2>&1  # (unpacks Warp)
pack
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
BENCH_TIMEOUT="${BENCH_TIMEOUT:-150}" STEPS="${STEPS:-6}" trees s25_wet 45 heater_behind_object,icicle before mid after
BENCH_TIMEOUT=100 STEPS=5 trees s25_dry 3 heater_behind_object,icicle mid after
