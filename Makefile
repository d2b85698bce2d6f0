# `make run` and `make test` create .venv from nothing when it is missing.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: run test bench clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --upgrade pip
	$(PY) -m pip install -e ".[dev]"
	touch $(STAMP)

run: $(STAMP)
	$(PY) -m trajopt.render worlds --out results/worlds

test: $(STAMP)
	$(PY) -m pytest -q --nbmake tests notebooks

# the benchmark tables (measurements, not tests); installs the peers of the `bench` extra
bench: $(STAMP)
	$(PY) -m pip install -e ".[dev,bench]"
	$(PY) benchmarks/search.py
	$(PY) benchmarks/warehouse_paths.py
	$(PY) benchmarks/trajectory.py

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis
