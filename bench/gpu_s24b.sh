#!/usr/bin/env bash
# The twenty-fourth session's third call: bench_paper.py --fast after 45 steps of run-in (wet
# states) on the four scenes that start dry, from three trees one after the other on one card:
# .before at cf3d079 (before the no-penetration change), .mid at c1cb52a (the no-penetration change
# and the wider heat rows) and this one (the water's forces on boundaries as the reactions of its
# own pairs: no boundary list walked; no-penetration counted over the rows).
source bench/gpu_pack.sh
NO_WARMUP=1 bash bench/gpu_session.sh pytest test/test_sph.py -k separate_pass >"$OUT/s24b_tests.log" 2>&1  # (unpacks Warp)
pack
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
BENCH_TIMEOUT="${BENCH_TIMEOUT:-150}" STEPS="${STEPS:-6}" trees s24_wet 45 heater_behind_object,icicle,ice_spike,large_melt before mid after
