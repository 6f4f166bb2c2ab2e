#!/usr/bin/env bash
# The twenty-sixth session's second call: heat's pair rows searched by the lanes of a block
# (heat.search_heat_rows). The pair-list tests on the card (the lanes' rows against the
# one-thread query's, entry for entry), then bench_ab.py's heat_search on one run of the wet
# heater, icicle and spike (45 steps of run-in), and bench_paper.py --fast after 45 steps.
source bench/gpu_pack.sh
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
NO_WARMUP=1 bash bench/gpu_session.sh pytest test/test_heat.py -k "pair or lanes" >"$OUT/s26b_tests.log" 2>&1
tail -3 "$OUT/s26b_tests.log"
pack
RUN_IN=45 BENCH_TIMEOUT="${BENCH_TIMEOUT:-150}" ab s26b heat_search "${SCENES:-heater_behind_object,icicle,ice_spike}"
