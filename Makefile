# Two entry points: `make demo` runs the demo, `make test` runs the test suite.
# Both use one virtual environment (.venv) and install ctkit into it non-editable, so the tests
# exercise the installed package, bundled robot files included. Each target installs only what it
# needs: the demo the runtime dependencies, the tests the `test` extra, lint the `dev` extra and
# the documentation the `docs` extra (stamp files in .venv record what is installed).
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
SOURCES := pyproject.toml $(shell find ctkit robots -type f -not -name '*.pyc' 2>/dev/null)
PYTEST_ARGS ?=

.PHONY: demo test lint docs gallery bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# $(VENV)/.installed-EXTRA: ctkit with the optional dependencies EXTRA ("runtime": none)
$(VENV)/.installed-%: $(BIN)/python $(SOURCES)
	$(BIN)/python -m pip install --quiet "$(if $(filter runtime,$*),.,.[$*])"
	touch $@

demo: $(VENV)/.installed-runtime
	$(BIN)/ctkit demo --out ctkit-output

test: $(VENV)/.installed-test
	$(BIN)/pytest $(PYTEST_ARGS)

bench: $(VENV)/.installed-runtime
	$(BIN)/ctkit bench --out ctkit-output

lint: $(VENV)/.installed-dev
	$(BIN)/ruff check ctkit robots tests examples benchmarks docs/conf.py docs/make_gallery.py
	$(BIN)/ruff format --check ctkit robots tests examples benchmarks docs/conf.py docs/make_gallery.py
	$(BIN)/mypy

# The documentation site, offline, warnings as errors: docs/_build/html/index.html.
docs: $(VENV)/.installed-docs
	$(BIN)/sphinx-build -W --keep-going -q -b html docs docs/_build/html

# Re-run every example and refresh the figures of the gallery page (minutes).
gallery: $(VENV)/.installed-runtime
	$(BIN)/python docs/make_gallery.py

clean:
	rm -rf $(VENV) build ctkit.egg-info ctkit-output docs/_build .pytest_cache .mypy_cache .ruff_cache
