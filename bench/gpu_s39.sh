# The thirty-ninth session's GPU call (after the first call copied .devwarp/a1 to /tmp/devwarp/a):
# the plan's speeds graph and the relabel graph tested on the card, then the trees before (.before:
# e179634, the relabel graph without the speeds graph) and after (this tree), then the statue and pour.
cat .devwarp/a2 >> /tmp/devwarp/a
source bench/gpu_pack.sh
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
unpack
ICE_MELT_TEST_DEVICE=cuda:0 timeout 220 python3 -m pytest -q -p no:cacheprovider test/test_adaptive_cfl.py \
  test/test_graph.py test/test_relabel_in_place.py > "$OUT/tests.log" 2>&1; tail -4 "$OUT/tests.log"; pack
STEPS=10 BENCH_TIMEOUT=120 trees s39 45 icicle,heater_behind_object,large_melt,ice_spike before mid after
STEPS=10 BENCH_TIMEOUT=150 SCENES=statue_in_hot_water trees s39_statue 20 x before mid after
STEPS=10 BENCH_TIMEOUT=150 SCENES=pour_into_glass trees s39_pour 30 x after
# every paper scene once more with Warp's example_sph at the same count (issue 12's per-substep bar)
timeout 200 python3 bench/bench_paper.py --device cuda:0 --fast --steps 5 --run-in 45 \
  --scenes icicle,heater_behind_object,large_melt,ice_spike,statue_in_hot_water,pour_into_glass \
  --json "$OUT/s39_sph.json" 2>"$OUT/s39_sph_err.log" | grep -v "^|---" | tee "$OUT/s39_sph.md"; pack
