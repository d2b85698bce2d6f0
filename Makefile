# `make run` and `make test` create .venv from nothing when it is missing.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: run test test-fast bench evaluate clean bytecode

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --upgrade pip
	$(PY) -m pip install -e ".[dev]"
	touch $(STAMP)

# the package's own bytecode, as pip writes it when it installs a package (an editable install
# does not): where PYTHONDONTWRITEBYTECODE is set (this project's machines and CI set it),
# Python would otherwise compile each module it imports of trajopt, search and constraints (88
# for `trajopt solve`) at every start, 0.3 s of its 2.6 s. compileall rewrites only what changed.
bytecode: $(STAMP)
	$(PY) -m compileall -q trajopt search constraints benchmarks

# the main job: the delivery mission (results/delivery) and the world figures (results/worlds)
run: $(STAMP) bytecode
	$(VENV)/bin/trajopt render worlds --out results/worlds
	$(VENV)/bin/trajopt render delivery --task examples/delivery.json --out results/delivery
	$(VENV)/bin/trajopt robustness --out results/robustness

test: $(STAMP) bytecode
	$(PY) -m pytest -q --nbmake tests notebooks

# the suite without the long tests (the whole delivery mission)
test-fast: $(STAMP) bytecode
	$(PY) -m pytest -q -m "not slow" tests

# the benchmark tables into docs/benchmarks.md (measurements, not tests); installs the peers of the `bench` extra
bench: $(STAMP) bytecode
	$(PY) -m pip install -e ".[dev,bench]"
	$(PY) benchmarks/run_all.py --out docs/benchmarks.md

# the paper's evaluation, Tables 5-9 with the paper's run counts, into results/evaluation (a few minutes)
evaluate: $(STAMP) bytecode
	$(VENV)/bin/trajopt evaluate --out results/evaluation

# the numba kernels cached on disk go too: numba's cache key leaves out the compile flags
# (nogil), so a kernel whose source file did not change would be loaded as compiled before
clean:
	rm -rf $(VENV) .pytest_cache .hypothesis
	find constraints search trajopt benchmarks -name '*.nbi' -delete -o -name '*.nbc' -delete -o -name '*.pyc' -delete
