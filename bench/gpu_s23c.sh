#!/usr/bin/env bash
# The twenty-third session's third pair of calls: the heat pair-row tests, then bench_ab.py's
# heat_rows switch (rows kept, now by one stamp read a row, against every row searched, on the
# same run of each scene).
source bench/gpu_pack.sh
NO_WARMUP=1 PYTEST_TIMEOUT="${PYTEST_TIMEOUT:-100}" bash bench/gpu_session.sh pytest test/test_heat.py -k "${TESTS_K:-pair or kept or rows}"
pack
ab s23c heat_rows ice_spike,heater_behind_object,icicle,large_melt
