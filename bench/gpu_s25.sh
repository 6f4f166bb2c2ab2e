#!/usr/bin/env bash
# The twenty-fifth session's call (after the one that copies .devwarp/a): bench_paper.py --fast on
# the heater (Fig. 8) and the icicle (Fig. 6), from .mid at 2c8b16c (the twenty-fourth session's
# final code: the water's forces on boundaries as reactions, no-penetration over the rows, rows of
# 24 heat pairs) and from this tree (the artificial viscosity's substep limit, which an adaptive
# plan no longer exceeds), one after the other on one card: after 45 steps of run-in (wet states),
# then after 3 (the dry start). Short of device time, no tests (the first line unpacks Warp).
source bench/gpu_pack.sh
NO_WARMUP=1 bash bench/gpu_session.sh pytest test/test_adaptive_cfl.py -k bounds >"$OUT/s25_tests.log" 2>&1
pack
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
BENCH_TIMEOUT="${BENCH_TIMEOUT:-130}" STEPS="${STEPS:-5}" trees s25_wet 45 heater_behind_object,icicle mid after
BENCH_TIMEOUT=90 STEPS=5 trees s25_dry 3 heater_behind_object,icicle mid after
