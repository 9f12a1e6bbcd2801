# kneesim: two commands for a fresh machine, `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
TEST_STAMP := $(VENV)/.installed-test

.PHONY: demo test venv bench lint viscoelastic-coefficients calibration clean clean-cache

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(TEST_STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $(STAMP) $@

venv: $(STAMP)

demo: $(STAMP)
	$(BIN)/kneesim run scenarios/nervous_leg.yaml -o results/nervous_leg.h5 --force
	$(BIN)/kneesim plot results/nervous_leg.h5 -o results/nervous_leg.png
	$(BIN)/kneesim run scenarios/knee_extension.yaml -o results/knee_extension.h5 --force
	$(BIN)/kneesim plot results/knee_extension.h5 -o results/knee_extension.png

# The suite runs on TEST_WORKERS processes (pytest-xdist), a test file per process at a
# time so that a module's fixtures are built once; TEST_WORKERS=0 runs it in one process.
TEST_WORKERS ?= 2
test: $(TEST_STAMP)
	$(BIN)/python -m pytest -n $(TEST_WORKERS) --dist loadfile

lint: $(TEST_STAMP)
	$(BIN)/ruff check kneesim tests benchmarks

bench: $(TEST_STAMP)
	$(BIN)/python benchmarks/run_benchmarks.py

# Re-derive the viscoelastic coefficients C0..C3 from the shipped multi-rate curves:
# acl_rate_curves.csv (loading, 0.01-0.5 1/s) for granados2015_table5, and
# acl_rate_curves_wide.csv (loading ramps at 12 even rates, 0.01-1.5 1/s) for lenhart2015.
viscoelastic-coefficients: $(STAMP)
	$(BIN)/python -m kneesim.parameters.generate_rate_curves kneesim/parameters/data/acl_rate_curves.csv
	$(BIN)/kneesim fit-viscoelastic kneesim/parameters/data/acl_rate_curves.csv
	$(BIN)/python -m kneesim.parameters.generate_rate_curves kneesim/parameters/data/acl_rate_curves_wide.csv --rate-max 1.5 --n-rates 12 --spacing linear
	$(BIN)/kneesim fit-viscoelastic kneesim/parameters/data/acl_rate_curves_wide.csv

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .hypothesis

# Remove numba's compiled kernels of every kneesim version (kneesim/_cache.py).
clean-cache:
	rm -rf "$${XDG_CACHE_HOME:-$$HOME/.cache}/kneesim"

# Grade the default knee against the physiological (P1-P4) and thesis (C1-C4, D1) targets
# (minutes). The table is the result: a missed target is reported, not a build failure.
calibration: $(STAMP)
	-$(BIN)/kneesim check -o results/check.md
