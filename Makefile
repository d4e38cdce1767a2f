# The README's commands: `make demo` (main job), `make test` (fast tier), `make test-all` (CI).
VENV ?= .venv
PY := $(VENV)/bin/python

$(VENV)/.installed: pyproject.toml
	python3 -m venv $(VENV)
	$(VENV)/bin/pip install -q -e '.[test]'
	touch $@

.PHONY: demo lint test test-all
demo: $(VENV)/.installed
	$(PY) examples/unveil.py

lint: $(VENV)/.installed
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

# Unit and small integration tests: every test not marked slow.
test: lint
	$(PY) -m pytest -q -m "not slow"

# Everything, the closed-loop success-rate regressions included.
test-all: lint
	$(PY) -m pytest -q
