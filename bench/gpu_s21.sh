#!/usr/bin/env bash
# The twenty-first session's call (device tool, after the first call that copied .devwarp/a): the
# tests of its GPU paths (the table on a GPU, the lanes' fitted_area, the body sums by block,
# union-find labels), then --fast from the tree in .before and from this one on the scenes its
# changes touch (example_sph beside the after run), then the statue and the spike with softer
# contacts and dfsph's warm start with Chebyshev. Outputs into $OUT, tarred into one file.
source bench/gpu_pack.sh
NO_WARMUP=1 PYTEST_TIMEOUT="${PYTEST_TIMEOUT:-120}" bash bench/gpu_session.sh pytest test/test_water_neighbours.py \
  test/test_exposed_area.py
pack
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
ICE_MELT_TEST_DEVICE=cuda:0 timeout 90 python3 -m pytest -q -p no:cacheprovider test/test_rigid_bodies.py \
  -k "body_sums or union_find or labels or dumbbell or splits" > "$OUT/gpu_rigid_tests.log" 2>&1
tail -3 "$OUT/gpu_rigid_tests.log"
pack
before_after s21 3 heater_behind_object,icicle,large_melt,ice_spike
timeout "${SOFT_TIMEOUT:-110}" python3 bench/bench_paper.py --device cuda:0 --fast --steps 5 --run-in 3 --no-example-sph \
  --scenes statue_in_hot_water,ice_spike --set contact.sag_fraction=0.08 --set solver.pressure_warm_start=true \
  --set solver.pressure_chebyshev_rho=0.9 --json "$OUT/s21_soft.json" 2>"$OUT/s21_soft_err.log" | grep -v "^|---" \
  | tee "$OUT/s21_soft.md"
pack
