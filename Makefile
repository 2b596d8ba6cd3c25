# Set-up and the two everyday jobs. Each target creates .venv when it is missing.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-core install bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(STAMP): $(BIN)/python pyproject.toml constraints.txt
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -c constraints.txt -e '.[all,dev]'
	touch $(STAMP)

# the core install alone (study, surveys, analysis: no simulator, no policy), for test-core
CORE_VENV := .venv-core
CORE_STAMP := $(CORE_VENV)/.installed

$(CORE_STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(CORE_VENV)
	$(CORE_VENV)/bin/pip install --quiet --upgrade pip
	$(CORE_VENV)/bin/pip install --quiet -c constraints.txt -e '.[dev]'
	touch $(CORE_STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/python -m hitl_study.demo

test: test-core $(STAMP)
	$(BIN)/python -m pytest -n 2 -q

# the analysis tests on the core install: nothing there may need an extra
test-core: $(CORE_STAMP)
	$(CORE_VENV)/bin/python -m pytest -n 2 -q tests/analysis tests/test_extras.py tests/test_imports.py

bench: $(STAMP)
	$(BIN)/hitl-study bench --out bench.json

clean:
	rm -rf $(VENV) $(CORE_VENV) .pytest_cache build *.egg-info
