# One command sets up and runs the main job (make run), one sets up and runs the tests (make test).
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: setup run test test-slow bench clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[test,ml]"
	touch $(STAMP)

setup: $(STAMP)

run: $(STAMP)
	$(PY) -m pmodes cycle --rpm 2000 --inlet-pressure-kpa 50

test: $(STAMP)
	$(PY) -m pytest -m "not slow" -q

test-slow: $(STAMP)
	$(PY) -m pytest -m slow -q

bench: $(STAMP)
	$(PY) benchmarks/engine_cycle.py

clean:
	rm -rf $(VENV) .pytest_cache
