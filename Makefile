# `make run` and `make test` create .venv from nothing when it is missing.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: run test test-fast bench evaluate clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --upgrade pip
	$(PY) -m pip install -e ".[dev]"
	touch $(STAMP)

# the main job: the delivery mission (results/delivery) and the world figures (results/worlds)
run: $(STAMP)
	$(VENV)/bin/trajopt render worlds --out results/worlds
	$(VENV)/bin/trajopt render delivery --task examples/delivery.json --out results/delivery
	$(VENV)/bin/trajopt robustness --out results/robustness

test: $(STAMP)
	$(PY) -m pytest -q --nbmake tests notebooks

# the suite without the long tests (the whole delivery mission)
test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not slow" tests

# the benchmark tables into docs/benchmarks.md (measurements, not tests); installs the peers of the `bench` extra
bench: $(STAMP)
	$(PY) -m pip install -e ".[dev,bench]"
	$(PY) benchmarks/run_all.py --out docs/benchmarks.md

# the paper's evaluation, Tables 5-9 with the paper's run counts, into results/evaluation (a few minutes)
evaluate: $(STAMP)
	$(VENV)/bin/trajopt evaluate --out results/evaluation

# the numba kernels cached on disk go too: numba's cache key leaves out the compile flags
# (nogil), so a kernel whose source file did not change would be loaded as compiled before
clean:
	rm -rf $(VENV) .pytest_cache .hypothesis
	find constraints search trajopt -name '*.nbi' -delete -o -name '*.nbc' -delete
