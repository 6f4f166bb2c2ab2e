# NOT RUN in the thirty-ninth session: no machine could be had after it was written (kept for the next).
# The thirty-ninth session's second GPU pair of calls (after the first copied .devwarp/a1 to
# /tmp/devwarp/a): --fast with solver.contact_limit=when_near and solver.coupling_relaxation=0.5
# (this tree) against --fast without them (.mid: 7e390c8), the statue first; the new tests on the card.
cat .devwarp/a2 >> /tmp/devwarp/a
source bench/gpu_pack.sh
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
unpack
STEPS=10 BENCH_TIMEOUT=150 SCENES=statue_in_hot_water trees s39b_statue 20 x mid after
ICE_MELT_TEST_DEVICE=cuda:0 timeout 150 python3 -m pytest -q -p no:cacheprovider test/test_contact_limit.py \
  > "$OUT/tests_b.log" 2>&1; tail -4 "$OUT/tests_b.log"; pack
STEPS=10 BENCH_TIMEOUT=100 trees s39b 45 large_melt,heater_behind_object mid after
STEPS=10 BENCH_TIMEOUT=100 SCENES=pour_into_glass trees s39b_pour 30 x after
