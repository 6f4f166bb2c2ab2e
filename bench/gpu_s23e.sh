#!/usr/bin/env bash
# The twenty-third session's wet-state figures on an H100: bench_paper.py --fast after 45 steps of
# run-in (the heater with meltwater, the icicle dripping), median of 15.
source bench/gpu_pack.sh
NO_WARMUP=1 bash bench/gpu_session.sh pytest test/test_heat.py -k kept >/dev/null 2>&1  # (unpacks Warp; two quick tests)
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
timeout "${BENCH_TIMEOUT:-300}" python3 bench/bench_paper.py --device cuda:0 --fast --steps "${STEPS:-15}" \
  --run-in "${RUN_IN:-45}" --no-example-sph --scenes "${SCENES:-heater_behind_object,icicle,ice_spike,large_melt}" \
  --json "$OUT/s23e_fast_wet.json" 2>"$OUT/s23e_fast_wet_err.log" | grep -v "^|---" | tee "$OUT/s23e_fast_wet.md"
pack
