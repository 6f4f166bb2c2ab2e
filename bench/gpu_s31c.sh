#!/usr/bin/env bash
# The thirty-first session's third GPU script (kept contact candidates, the code as it stands):
#   bash bench/gpu_s31c.sh long   large_melt and the heater, 30 timed steps after 45 (--fast); the 1M dragon
#                                 (voxel_size_m=0.001) with the candidates queried every substep and kept,
#                                 10 timed steps after 10; then the contact, graph and dry-substep tests
source bench/gpu_pack.sh
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
unpack
run() {  # TAG TIMEOUT ARGS...
  local tag=$1 t=$2; shift 2
  timeout "$t" python3 bench/bench_paper.py --device cuda:0 --fast --no-example-sph "$@" --json "$OUT/s31c_$tag.json" \
    2>"$OUT/s31c_${tag}_err.log" | grep -v "^|---" | tail -1 | cut -c1-400
  pack
}
run long 300 --steps 30 --run-in 45 --scenes large_melt,heater_behind_object
for v in 0 1; do
  run 1m_$v 200 --steps 10 --run-in 10 --scenes large_melt --set voxel_size_m=0.001 --switch keep_contact_lists=$v
done
ICE_MELT_TEST_DEVICE=cuda:0 timeout 300 python3 -m pytest -q test/test_contact_interior.py test/test_graph.py \
  test/test_contact_stiffness.py -p no:cacheprovider >"$OUT/s31c_tests.log" 2>&1
tail -3 "$OUT/s31c_tests.log"
pack
