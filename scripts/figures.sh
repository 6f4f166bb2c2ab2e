#!/usr/bin/env bash
# Regenerate docs/ (snapshots, melt curves, scene pages, index): installs the docs' extra
# dependencies (docs/requirements.txt: matplotlib, Pillow) into .venv, then runs docs/make_figures.py.
#   bash scripts/figures.sh [SCENE ...]
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x .venv/bin/python ] || bash scripts/setup.sh
.venv/bin/python -m pip install -q -r docs/requirements.txt
exec .venv/bin/python docs/make_figures.py "$@"
