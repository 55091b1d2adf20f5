#!/bin/sh
# Run the extremitypathfinder half of tests/test_optimal_crosscheck.py. extremitypathfinder
# 2.7 pins numpy < 2, so it gets a venv of its own (VENV, default /tmp/archie-epf), built on
# the first run from PyPI. Usage, from anywhere:  sh tests/crosscheck_epf.sh [VENV]
set -e
here=$(cd "$(dirname "$0")/.." && pwd)
venv=${1:-/tmp/archie-epf}
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install -q "numpy<2" extremitypathfinder shapely pytest pytest-timeout
fi
cd "$here"
PYTHONPATH="$here" exec "$venv/bin/python" -m pytest -q -p no:cacheprovider \
    tests/test_optimal_crosscheck.py -k extremitypathfinder
