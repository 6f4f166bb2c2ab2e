#!/usr/bin/env bash
# The twenty-sixth session's fourth call: heat's rows searched by one thread a row or by lanes,
# chosen by their count (heat.HeatPairs.lane_rows). The pair-list tests on the card, then
# bench_ab.py's heat_search (a thread a row, lanes always, lanes to 4/8 rows a block, 32 one-warp blocks a multiprocessor, each lane keeping its pairs from its walk) on one
# run each of the wet heater, icicle and spike (45 steps of run-in).
source bench/gpu_pack.sh
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
NO_WARMUP=1 bash bench/gpu_session.sh pytest test/test_heat.py -k "pair or lanes" >"$OUT/s26d_tests.log" 2>&1
tail -3 "$OUT/s26d_tests.log"
pack
RUN_IN=45 BENCH_TIMEOUT="${BENCH_TIMEOUT:-450}" ab s26d heat_search "${SCENES:-heater_behind_object,icicle,ice_spike}"
