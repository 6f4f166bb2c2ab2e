#!/usr/bin/env bash
# The twenty-sixth session's first measurement call (after the one that copies .devwarp/a): where a
# wet step's time goes. bench_paper.py --fast after 45 steps on the heater (Fig. 8), the icicle
# (Fig. 6), the spike (Fig. 10) and large_melt (Fig. 5): the step, every kernel (the hash grid's
# own builtin kernels and its sort included) and one grid rebuild replayed alone.
source bench/gpu_pack.sh
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
NO_WARMUP=1 bash bench/gpu_session.sh pytest test/test_adaptive_cfl.py -k bounds >"$OUT/s26_unpack.log" 2>&1
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader | tee "$OUT/gpu.txt"
BENCH_TIMEOUT="${BENCH_TIMEOUT:-200}" STEPS=5 trees s26_wet 45 "${SCENES:-heater_behind_object,icicle,ice_spike,large_melt}" after
