#!/usr/bin/env bash
# Builds the ROS interface packages with ament_cmake from the Jazzy wheels in .venv and installs
# them into the venv prefix (so `import ice_melt_msgs.msg` works with nothing set):
#   vendor/simulation_interfaces  the simulation interfaces standard 1.5.1, as released (not a wheel)
#   vendor/tf2_msgs               tf2_msgs of Jazzy (geometry2 0.36.4), as released (not a wheel)
#   msg_defs/ice_melt_msgs        this project's interfaces
# On a normal Jazzy install, `colcon build` builds ice_melt_msgs and simulation_interfaces comes
# from its release package.
set -euo pipefail
cd "$(dirname "$0")/.."
venv="$(cd .venv && pwd)"
export CMAKE_PREFIX_PATH="$venv" AMENT_PREFIX_PATH="$venv"
export PATH="$venv/bin:$PATH"
build_one() {  # SOURCE_DIR NAME [extra cmake args]
  local src="$1" name="$2"; shift 2
  local build="build/$name"
  mkdir -p "$build"
  cmake -S "$src" -B "$build" -DCMAKE_INSTALL_PREFIX="$venv" -DPython3_EXECUTABLE="$venv/bin/python3" \
    -DBUILD_TESTING=OFF -DCMAKE_BUILD_TYPE=Release "$@" > "$build/configure.log" 2>&1 \
    || { tail -40 "$build/configure.log"; exit 1; }
  cmake --build "$build" -j2 > "$build/build.log" 2>&1 || { tail -40 "$build/build.log"; exit 1; }
  cmake --install "$build" > "$build/install.log" 2>&1 || { tail -20 "$build/install.log"; exit 1; }
}
# (the PyPI wheels' broken include paths: see scripts/cmake/drop_missing_includes.cmake; a normal
# Jazzy install needs none of this, and the packages' own CMakeLists know nothing of it)
fix="-DCMAKE_PROJECT_INCLUDE=$(pwd)/scripts/cmake/drop_missing_includes.cmake"
build_one vendor/simulation_interfaces simulation_interfaces "$fix"
build_one vendor/tf2_msgs tf2_msgs "$fix"
build_one msg_defs/ice_melt_msgs ice_melt_msgs "$fix"
