#!/usr/bin/env bash
# The twenty-fourth session's last device time (~250 s): one same-run A/B, bench_ab.py
# heat_row_width on the spike after 45 steps of run-in (rows of 24 against rows of 16).
source bench/gpu_pack.sh
NO_WARMUP=1 bash bench/gpu_session.sh pytest test/test_heat.py -k pairs_within >"$OUT/s24d_tests.log" 2>&1  # (unpacks Warp)
pack
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
RUN_IN=45 BENCH_TIMEOUT="${BENCH_TIMEOUT:-170}" ab s24d heat_row_width ice_spike
