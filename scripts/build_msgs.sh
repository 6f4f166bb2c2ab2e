#!/usr/bin/env bash
# Builds the ROS interface package msg_defs/ice_melt_msgs with ament_cmake from the Jazzy wheels in
# .venv and installs it into the venv prefix (so `import ice_melt_msgs.msg` works with nothing set).
# On a normal Jazzy install, `colcon build` builds it instead.
set -euo pipefail
cd "$(dirname "$0")/.."
venv="$(cd .venv && pwd)"
build=build/ice_melt_msgs
mkdir -p "$build"
export CMAKE_PREFIX_PATH="$venv" AMENT_PREFIX_PATH="$venv"
export PATH="$venv/bin:$PATH"
cmake -S msg_defs/ice_melt_msgs -B "$build" -DCMAKE_INSTALL_PREFIX="$venv" \
  -DPython3_EXECUTABLE="$venv/bin/python3" -DBUILD_TESTING=OFF -DCMAKE_BUILD_TYPE=Release > "$build/configure.log" 2>&1 \
  || { tail -40 "$build/configure.log"; exit 1; }
cmake --build "$build" -j2 > "$build/build.log" 2>&1 || { tail -40 "$build/build.log"; exit 1; }
cmake --install "$build" > "$build/install.log" 2>&1 || { tail -20 "$build/install.log"; exit 1; }
