#!/usr/bin/env bash
# The twenty-fifth session's second measurement call (on the machine the first left warm: Warp
# already unpacked): bench_paper.py --fast after 45 steps (wet) on the spike, large_melt and the
# statue from .before (cf3d079, before the twenty-fourth session), .mid (2c8b16c, its final code)
# and this tree; then bench_ab.py's lane_blocks on the heater and heat_row_width on the spike.
source bench/gpu_pack.sh
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader | tee "$OUT/gpu.txt"
BENCH_TIMEOUT=75 STEPS=5 trees s25b_wet 45 ice_spike,large_melt before mid after
BENCH_TIMEOUT=60 STEPS=3 trees s25b_statue 10 statue_in_hot_water mid after
RUN_IN=45 BENCH_TIMEOUT=70 ab s25b heat_row_width ice_spike
RUN_IN=45 BENCH_TIMEOUT=90 ab s25b lane_blocks heater_behind_object
