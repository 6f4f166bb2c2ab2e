#!/usr/bin/env bash
# A call of a device-tool session (see ../shared/device/README.md), after a first call that copied
# .devwarp/a to /tmp/devwarp/a: unpack Warp (part b carried now) and the pure-Python dependencies
# carried as wheels in .devwheels, once per machine; then
#   bash bench/gpu_session.sh tests   the solver tests on cuda:0
#   bash bench/gpu_session.sh bench   the benchmarks (solver, radiation, bodies, gripper)
#   bash bench/gpu_session.sh all     both
#   bash bench/gpu_session.sh surfaces  the surface tests on cuda:0, bench_surfaces.py (cost, README picture)
#   bash bench/gpu_session.sh paper     the surface and exposed-area tests, then bench_paper.py (the paper's scenes)
#   bash bench/gpu_session.sh dfsph     the dfsph tests, then bench_paper.py with tait and with dfsph
#   bash bench/gpu_session.sh adaptive  the adaptive-CFL tests, then bench_paper.py with dfsph, static and adaptive CFL
#   bash bench/gpu_session.sh heat      the heat tests, then bench_paper.py with heat's direct kernel and its pair list
#   bash bench/gpu_session.sh contacts  the contact-stiffness tests, then bench_paper.py with dfsph: springs per particle,
#                                       per body at a 2 % sag (twice the contact limit; the counting pass is the split's
#                                       contacts), and that with adaptive_cfl (SCENES: the four contact-bound by default)
#   bash bench/gpu_session.sh now       bench_paper.py on the six scenes as the code stands: tait (the default), dfsph,
#                                       fast (dfsph, springs per body at a 2 % sag, adaptive_cfl) and fast_rkl (that with
#                                       solver.heat_stepping=rkl1); VARIANTS picks some of "tait dfsph fast fast_rkl
#                                       fast_cheb fast_cfl tait_rkl" (tait_rkl: the default with rkl1; fast_cheb: fast_rkl with
#                                       solver.pressure_chebyshev_rho=0.9; fast_cfl: fast_rkl with solver.heat_interval=cfl,
#                                       what --fast sets since 2026-12-23; fast_cfl_cheb: that with Chebyshev's rho 0.9;
#                                       a _warm before it adds solver.pressure_warm_start: fast_cfl_warm, fast_cfl_warm_cheb)
#   bash bench/gpu_session.sh fifteenth the fifteenth session's three exact changes: their tests, then bench_paper.py as the
#                                       code stands and without them (--all-contacts: no interior skip in the contact passes;
#                                       --separate-tension: Eq. 4 in its own pass; --all-force-sums: zero forces added to the
#                                       bodies' sums; SCENES: the six by default)
#   bash bench/gpu_session.sh before    bench_paper.py from the tree in .before (a git worktree of an earlier commit, carried:
#                                       `git worktree add .before REV; echo /.before/ >> .git/info/exclude`) and from this
#                                       one, one after the other: a before/after on one card (SCENES, STEPS, RUN_IN,
#                                       BENCH_TIMEOUT, NO_TESTS, NO_WARMUP shorten it)
#   bash bench/gpu_session.sh lanes     the water's passes over lists with lanes sharing a particle's cells, against the
#                                       per-particle kernels of the tree in .before (as for before): the water tests, then
#                                       bench_paper.py from both trees for each of VARIANTS (default "tait fast_rkl")
#   bash bench/gpu_session.sh pytest ARGS...  pytest on cuda:0 with these arguments, failures in full
set -uo pipefail
mode="${1:-tests}"
mkdir -p /tmp/site
if [ ! -d /tmp/site/warp ]; then
  cat /tmp/devwarp/a .devwarp/b | xz -dc | tar -C /tmp/site -xf - || exit 1
  pip install -q --no-index --no-deps --target /tmp/site2 .devwheels/*.whl >/dev/null 2>&1 || exit 1
fi
export PYTHONPATH=/tmp/site:/tmp/site2:$PWD PYTHONUNBUFFERED=1
OUT=${OUT:-/tmp/out}
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader | tee "$OUT/gpu.txt"

gpu_pytest() {  # TIMEOUT LINES LOG PYTEST_ARGS...: pytest on cuda:0, its whole log kept in $OUT/LOG, its last LINES lines shown
  local t=$1 lines=$2 log=$3
  shift 3
  ICE_MELT_TEST_DEVICE=cuda:0 timeout "$t" python3 -m pytest -q -p no:cacheprovider "$@" 2>&1 | tee "$OUT/$log" | tail -"$lines"
}

paper_variant() {  # NAME TIMEOUT STEPS RUN_IN BENCH_ARGS...: bench_paper.py into $OUT/bench_paper_NAME.{md,json,_err.log}
  local name=$1 t=$2 steps=$3 run_in=$4
  shift 4
  timeout "$t" python3 bench/bench_paper.py --device cuda:0 --steps "$steps" --run-in "$run_in" --no-example-sph \
    "$@" --json "$OUT/bench_paper_$name.json" 2>"$OUT/bench_paper_${name}_err.log" | tee "$OUT/bench_paper_$name.md"
}
[ -z "${NO_WARMUP:-}" ] && python3 -m ice_melt_sim.warmup cuda:0 2>&1 | tail -1
if [ "$mode" = tests ] || [ "$mode" = all ]; then
  # the ROS tests skip themselves there (no rclpy on the GPU machine); the solver tests run on cuda:0
  gpu_pytest 540 15 gpu_tests.log test --deselect test/test_scene.py::test_cli_run_writes_stats_and_state
fi
if [ "$mode" = bench ] || [ "$mode" = all ]; then
  timeout 560 python3 bench/bench_solver.py --device cuda:0 --sizes "${SIZES:-10000,240000}" --substeps 50 \
    --radiation "${PHOTONS:-100000,1000000}" --bodies "${BODIES:-60000,1000000}" --gripper "${GRIPPER:-0.005,0.0025}" \
    --json "$OUT/bench_cuda.json" 2>"$OUT/bench_err.log" | tee "$OUT/bench_cuda.md"
fi
if [ "$mode" = surfaces ]; then
  gpu_pytest 200 5 gpu_surface_tests.log test/test_surfaces.py test/test_exposed_area.py
  timeout 380 python3 bench/bench_surfaces.py --device cuda:0 --out "$OUT" 2>"$OUT/bench_surfaces_err.log" | tail -40
fi
if [ "$mode" = pytest ]; then
  shift
  gpu_pytest "${PYTEST_TIMEOUT:-540}" 120 gpu_pytest.log "$@"
fi
if [ "$mode" = dfsph ]; then
  # issue 11/12: the dfsph tests on cuda:0, then the paper scenes with each pressure model (same card, same call)
  gpu_pytest 100 40 gpu_dfsph_tests.log test/test_dfsph.py
  for m in tait dfsph dfsph_warm; do
    extra=(--set solver.pressure_model=${m%_warm})
    [ "$m" = dfsph_warm ] && extra+=(--set solver.pressure_warm_start=true)
    paper_variant "$m" 170 3 2 "${extra[@]}"
  done
fi
if [ "$mode" = adaptive ]; then
  # issue 12: dfsph with the static CFL limit against solver.adaptive_cfl (same card, same call)
  gpu_pytest 100 20 gpu_adaptive_tests.log test/test_adaptive_cfl.py
  for m in dfsph dfsph_adaptive; do
    extra=(--set solver.pressure_model=dfsph)
    [ "$m" = dfsph_adaptive ] && extra+=(--set solver.adaptive_cfl=true)
    paper_variant "$m" 200 5 3 "${extra[@]}"
  done
fi
if [ "$mode" = contacts ]; then
  # issue 12: contact.stiffness_scaling particle against body (the contact substep limit doubled), same card, same call
  gpu_pytest 60 10 gpu_contact_tests.log test/test_contact_stiffness.py
  for v in particle sag2 sag2_adaptive; do
    extra=(--set solver.pressure_model=dfsph)
    [ "$v" = particle ] && extra+=(--set contact.stiffness_scaling=particle)
    [ "$v" != particle ] && extra+=(--set contact.stiffness_scaling=body --set contact.sag_fraction=0.02)
    [ "$v" = sag2_adaptive ] && extra+=(--set solver.adaptive_cfl=true)
    paper_variant "contacts_$v" 170 3 2 --scenes "${SCENES:-large_melt,pour_into_glass,statue_in_hot_water,ice_spike}" \
      "${extra[@]}"
  done
fi
variant_args() {  # VARIANT: bench_paper.py's --set options for it, into the array extra
  extra=(--set solver.pressure_model=${1/fast*/dfsph})
  [ "${1#fast}" != "$1" ] && extra+=(--set contact.stiffness_scaling=body --set contact.sag_fraction=0.02 --set solver.adaptive_cfl=true)
  [ "$1" = fast_rkl ] || [ "$1" = fast_cheb ] || [ "${1#fast_cfl}" != "$1" ] && extra+=(--set solver.heat_stepping=rkl1)
  [ "${1#fast_cfl}" != "$1" ] && extra+=(--set solver.heat_interval=cfl)
  [ "${1%cheb}" != "$1" ] && extra+=(--set solver.pressure_chebyshev_rho=0.9)
  [ "${1#*_warm}" != "$1" ] && extra+=(--set solver.pressure_warm_start=true)
  [ "$1" = tait_rkl ] && extra=(--set solver.heat_stepping=rkl1)
  return 0
}
if [ "$mode" = now ]; then
  # every configuration on one card in one call (no tests: the other modes run them)
  for v in ${VARIANTS:-tait dfsph fast fast_rkl}; do
    variant_args "$v"
    paper_variant "now_$v" "${BENCH_TIMEOUT:-180}" "${STEPS:-3}" "${RUN_IN:-2}" ${SCENES:+--scenes $SCENES} "${extra[@]}"
  done
fi
if [ "$mode" = lanes ]; then
  # the water's passes over lists, a block's lanes sharing a particle's cells (neighbour_lanes), against the
  # per-particle kernels of the tree in .before: the water tests on cuda:0, then each variant from both trees
  [ -z "${NO_TESTS:-}" ] && gpu_pytest "${PYTEST_TIMEOUT:-150}" 25 gpu_lanes_tests.log test/test_sph.py test/test_dfsph.py \
    test/test_carried_density.py -k "${TESTS_K:-hydrostatics or interfacial_tension_in or skip_their or still_water_comes or carried_density_brings or submerged_probe or drips}"
  for v in ${VARIANTS:-tait fast_rkl}; do
    variant_args "$v"
    for t in after before; do
      root=$PWD
      [ "$t" = before ] && root=$PWD/.before
      (cd "$root" && PYTHONPATH=/tmp/site:/tmp/site2:$root timeout "${BENCH_TIMEOUT:-120}" python3 bench/bench_paper.py \
         --device cuda:0 --steps "${STEPS:-3}" --run-in "${RUN_IN:-2}" --no-example-sph ${SCENES:+--scenes $SCENES} \
         "${extra[@]}" --json "$OUT/bench_paper_lanes_${v}_$t.json" 2>"$OUT/bench_paper_lanes_${v}_${t}_err.log" \
         | grep -v "^|---" | tee "$OUT/bench_paper_lanes_${v}_$t.md")
    done
  done
fi
if [ "$mode" = fifteenth ]; then
  [ -z "${NO_TESTS:-}" ] && gpu_pytest 100 10 gpu_fifteenth_tests.log test/test_contact_interior.py test/test_sph.py \
    -k "interior or interfacial_tension_in"
  for v in after before; do
    extra=()
    [ "$v" = before ] && extra+=(--all-contacts --separate-tension --all-force-sums)
    paper_variant "fifteenth_$v" "${BENCH_TIMEOUT:-180}" "${STEPS:-3}" "${RUN_IN:-2}" ${SCENES:+--scenes $SCENES} "${extra[@]}"
  done
fi
if [ "$mode" = heat ]; then
  # issue 12: heat's sub-cycles over the pair list against the direct kernel (same card, same call)
  gpu_pytest 120 20 gpu_heat_tests.log test/test_heat.py test/test_phase_change.py
  for v in direct pairs; do
    extra=(--set "solver.pressure_model=${PRESSURE:-tait}")
    [ "$v" = direct ] && extra+=(--heat-direct)
    paper_variant "heat_$v" 200 3 2 "${extra[@]}"
  done
fi
if [ "$mode" = before ]; then
  [ -z "${NO_TESTS:-}" ] && gpu_pytest 80 20 gpu_same_runs_tests.log test/test_heat.py test/test_sph.py -k "pair_list or skip_their"
  for v in before after; do
    root=$PWD
    [ "$v" = before ] && root=$PWD/.before
    (cd "$root" && PYTHONPATH=/tmp/site:/tmp/site2:$root timeout "${BENCH_TIMEOUT:-220}" python3 bench/bench_paper.py --device cuda:0 \
       --steps "${STEPS:-3}" --run-in "${RUN_IN:-2}" --no-example-sph ${SCENES:+--scenes $SCENES} ${SET:+--set $SET} --json "$OUT/bench_paper_$v.json" \
       2>"$OUT/bench_paper_${v}_err.log" | tee "$OUT/bench_paper_$v.md")
  done
fi
if [ "$mode" = paper ]; then
  ICE_MELT_TEST_DEVICE=cuda:0 timeout 200 python3 -m pytest -q -p no:cacheprovider test/test_surfaces.py \
    test/test_exposed_area.py test/test_paper_scale.py 2>&1 | tail -5 | tee "$OUT/gpu_tests.log"
  timeout 500 python3 bench/bench_paper.py --device cuda:0 --json "$OUT/bench_paper.json" 2>"$OUT/bench_paper_err.log" \
    | tee "$OUT/bench_paper.md"
fi
