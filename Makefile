# Two commands on a fresh machine (Python >= 3.11, PyPI reachable):
#   make demo   -- install into .venv, run the main job on built-in sample data, pictures in ./out/
#   make test   -- install into .venv (with test extras) and run the whole test suite
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin

.PHONY: demo test install install-test bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

# `hdmesh warmup` compiles the numba kernels into their on-disk cache once, two processes at once,
# so that the demo, the tests and a user's first command do not each wait for it
install: $(BIN)/python
	$(BIN)/python -m pip install -q -e ".[video]"
	$(BIN)/hdmesh warmup

install-test: $(BIN)/python
	$(BIN)/python -m pip install -q -e ".[test]"
	$(BIN)/hdmesh warmup

demo: install
	$(BIN)/hdmesh demo -o out

test: install-test
	$(BIN)/python -m pytest -q

bench: $(BIN)/python
	$(BIN)/python -m pip install -q -e ".[bench]"
	$(BIN)/python bench/run_all.py

clean:
	rm -rf out .pytest_cache build src/*.egg-info
