# The two commands of the README: `make demo` (the main job) and `make test` (the tests).
# Each creates .venv and installs the package with what it needs on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

# A second environment with the MuJoCo 3.x release that myo-sim's pin (mujoco<4) selects,
# installed in one command as a user would: our package, myo-sim and their dependencies
MJ3_VENV := .venv-mujoco3
MJ3_STAMP := $(MJ3_VENV)/.installed

.PHONY: demo test test-mujoco3 bench clean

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

$(MJ3_STAMP): pyproject.toml Makefile
	test -x $(MJ3_VENV)/bin/python || $(PYTHON) -m venv $(MJ3_VENV)
	$(MJ3_VENV)/bin/python -m pip install --quiet --upgrade pip
	$(MJ3_VENV)/bin/python -m pip install --quiet -e '.[test]' myo-sim 'mujoco<4'
	touch $(MJ3_STAMP)

# test-mujoco3 first, so that the whole suite's summary is the last line printed; the suite
# runs in TEST_JOBS processes (pytest-xdist), a test file to a process (module fixtures shared)
TEST_JOBS ?= 2
test: $(STAMP) test-mujoco3
	$(BIN)/python -m pytest -n $(TEST_JOBS) --dist loadfile

# myo-sim's elbow and legs loaded, converted and run on MuJoCo 3.x (a Numba cache of its own:
# the package's cache belongs to the main environment)
test-mujoco3: $(MJ3_STAMP)
	$(MJ3_VENV)/bin/python -c "import mujoco; from importlib.metadata import version as v; \
		print('MuJoCo', mujoco.__version__, '+ myo-sim', v('myo-sim'))"
	NUMBA_CACHE_DIR=$(MJ3_VENV)/numba-cache $(MJ3_VENV)/bin/python -m pytest -q \
		-p no:cacheprovider -m myo_sim tests/test_interop_mujoco.py

bench: $(STAMP)
	$(BIN)/python benchmarks/kernel.py

clean:
	rm -rf $(VENV) $(MJ3_VENV) results .pytest_cache
