#!/usr/bin/env bash
# The twenty-third session's last pair of calls: bench_paper.py --fast on the six paper scenes as
# the code stands (3 steps of run-in, as the twenty-first session's table; example_sph beside each),
# for issue 12's bars.
source bench/gpu_pack.sh
NO_WARMUP=1 bash bench/gpu_session.sh pytest test/test_heat.py -k kept >/dev/null 2>&1  # (unpacks Warp; two quick tests)
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
timeout "${BENCH_TIMEOUT:-420}" python3 bench/bench_paper.py --device cuda:0 --fast --steps "${STEPS:-5}" \
  --run-in "${RUN_IN:-3}" --scenes "${SCENES:-large_melt,icicle,heater_behind_object,ice_spike,statue_in_hot_water,pour_into_glass}" \
  --json "$OUT/s23d_fast.json" 2>"$OUT/s23d_fast_err.log" | grep -v "^|---" | tee "$OUT/s23d_fast.md"
pack
