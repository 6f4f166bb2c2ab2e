#!/usr/bin/env bash
# The twenty-third session's second pair of calls: the table test with its tolerance for a
# stiffness's cancellation, the heat pair-row tests, then bench_ab.py's heat_rows switch (rows kept
# against every row searched, on the same run of each scene) on the scenes where the first call's
# before/after pair saw build_heat_pairs slower (spike, heater, statue) and faster (icicle, large_melt).
source bench/gpu_pack.sh
NO_WARMUP=1 PYTEST_TIMEOUT="${PYTEST_TIMEOUT:-120}" bash bench/gpu_session.sh pytest test/test_heat.py \
  test/test_water_neighbours.py -k "${TESTS_K:-each_pass or pair or kept or rows}"
pack
ab s23 heat_rows ice_spike,heater_behind_object,icicle,statue_in_hot_water,large_melt
