# The two commands of the README: `make demo` (the main job) and `make test` (the tests).
# Each creates .venv and installs the package with what it needs on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test bench clean

$(STAMP): pyproject.toml Makefile
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,bench,ray,video]'
	# myo-sim's models for the conversion tests: without its dependencies, since its pin
	# (mujoco<4) would replace our MuJoCo; its model builders run on MuJoCo 4 (tested)
	$(BIN)/python -m pip install --quiet --no-deps 'myo-sim>=0.2.3'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/myotendon demo --out results --overwrite

test: $(STAMP)
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/python benchmarks/kernel.py

clean:
	rm -rf $(VENV) results .pytest_cache
