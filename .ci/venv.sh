# new_venv DIR: a fresh virtual environment. pip is upgraded from the network only when the
# venv's own is too old for editable installs from pyproject.toml (PEP 660, pip 21.3).
new_venv() {
    python3 -m venv "$1"
    if ! "$1/bin/python" -c 'import sys, pip; sys.exit(tuple(map(int, pip.__version__.split(".")[:2])) < (21, 3))'
    then
        "$1/bin/python" -m pip install --quiet --upgrade pip
    fi
}
