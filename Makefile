# Two entry points: `make demo` runs the demo, `make test` runs the test suite.
# Each creates the virtual environment it needs (.venv) and installs ctkit into it (non-editable,
# so the tests exercise the installed package, bundled robot files included).
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
SOURCES := pyproject.toml $(shell find ctkit robots -type f -not -name '*.pyc' 2>/dev/null)

.PHONY: demo test lint bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: $(BIN)/python $(SOURCES)
	$(BIN)/python -m pip install --quiet ".[dev]"
	touch $@

demo: $(VENV)/.installed
	$(BIN)/ctkit demo --out ctkit-output

test: $(VENV)/.installed
	$(BIN)/pytest

bench: $(VENV)/.installed
	$(BIN)/ctkit bench --out ctkit-output

lint: $(VENV)/.installed
	$(BIN)/ruff check ctkit robots tests examples benchmarks
	$(BIN)/ruff format --check ctkit robots tests examples benchmarks
	$(BIN)/mypy

clean:
	rm -rf $(VENV) build ctkit.egg-info ctkit-output .pytest_cache .mypy_cache .ruff_cache
