#!/usr/bin/env bash
# The twenty-seventh session's last call: the floating block's readings on the card
# (bench/float_gpu_probe.py), then bench_paper.py --fast as the code stands on the four wet paper
# scenes after 45 steps, 15 timed steps each (median and mean).
source bench/gpu_pack.sh
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
mkdir -p /tmp/site && [ -d /tmp/site/warp ] || { cat /tmp/devwarp/a .devwarp/b | xz -dc | tar -C /tmp/site -xf - && \
  pip install -q --no-index --no-deps --target /tmp/site2 .devwheels/*.whl >/dev/null 2>&1; }
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader | tee "$OUT/gpu.txt"
timeout 90 python3 bench/float_gpu_probe.py --device cuda:0 > "$OUT/s27c_float_probe.log" 2>&1; tail -32 "$OUT/s27c_float_probe.log"
pack
timeout "${BENCH_TIMEOUT:-330}" python3 bench/bench_paper.py --device cuda:0 --fast --steps 15 --run-in 45 --no-example-sph \
  --scenes "${SCENES:-ice_spike,heater_behind_object,icicle,large_melt}" --json "$OUT/s27c_wet.json" 2>"$OUT/s27c_err.log" \
  | grep -v "^|---" | tee "$OUT/s27c_wet.md"
pack
