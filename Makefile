# Quick start: `make demo`, `make check` (fast tests) and `make test` (the whole suite, as CI
# runs it). Each creates .venv in the repo root when needed.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DEVSTAMP := $(VENV)/.installed-dev
# Two pytest workers (pytest-xdist) for the whole suite: the machine has two cores.
WORKERS ?= 2
# Bytecode caching stays on even where the environment turns it off (PYTHONDONTWRITEBYTECODE=1,
# common in containers): the suite starts about a hundred Python processes (CLI subprocesses,
# notebook kernels, Dask workers), each of which would compile the package again, and pytest
# would rewrite every test module's asserts again in each worker. Measured on the two-core
# machine (when the suite was a third of its size): pytest 55-58 s with it, 64-68 s without
# (docs/development.md). The whole `make test` takes 4-6 min on two cores now.
unexport PYTHONDONTWRITEBYTECODE

.PHONY: demo test check lint bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -q -e .
	touch $@

$(DEVSTAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -q -e '.[dev]'
	touch $(STAMP) $@

demo: $(STAMP)
	$(BIN)/fault-tolerance analyze table2-7r
	$(BIN)/fault-tolerance analyze panda
	$(BIN)/fault-tolerance analyze panda --q 0.3,-0.5,0.2,-2.0,0.1,1.8,0.6
	$(BIN)/fault-tolerance map panda --samples 20000 --voxel 0.1

lint: $(DEVSTAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy fault_tolerance

# The whole suite (notebooks, browser screenshots, random-start searches, the wheel install).
test: $(DEVSTAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy fault_tolerance
	$(BIN)/python -m pytest -n $(WORKERS) --dist loadgroup

# The fast lane for development: every test not marked slow, on the same two workers (<= 15 s;
# one process takes 15-19 s, most of the difference being the imports each test process pays
# once). Slow = over 0.3 CPU s, or a notebook, browser, Dask cluster or pip install
# (docs/development.md); the run ends with any unmarked test over 0.3 s (a worker's first test
# pays that worker's imports). `pytest --cpu-durations=30` ranks tests by CPU.
check: $(DEVSTAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy fault_tolerance
	$(BIN)/python -m pytest -q -n $(WORKERS) -m "not slow"

# The benchmarks need every extra (Dask for map, rank, ftw and path; numba; pyarrow): [dev]
# has them all.
bench: $(DEVSTAMP)
	for f in benchmarks/bench_*.py; do $(BIN)/python $$f || exit 1; done

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .ruff_cache .mypy_cache
