# Two entry points: `make demo` runs the demo, `make test` runs the test suite.
# Both use one virtual environment (.venv) and install ctkit into it non-editable, so the tests
# exercise the installed package, bundled robot files included. Each target installs only what it
# needs: the demo the runtime dependencies, the tests the `test` extra, lint the `dev` extra and
# the documentation the `docs` extra (stamp files in .venv record what is installed).
# Both also build the compiled kernel (kernel/: 54 s of compiler CPU time, 2 min 18 s measured on
# two busy cores, plus the first download of its build tools) against the Pinocchio just
# installed; without a C++ compiler that step says so and ctkit runs its Python loops.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
SOURCES := pyproject.toml $(shell find ctkit robots -type f -not -name '*.pyc' 2>/dev/null)
KERNEL_SOURCES := kernel/pyproject.toml kernel/CMakeLists.txt $(wildcard kernel/src/*.* kernel/src/ctkit_kernel/*.py)
# what the kernel's build needs beside the Pinocchio that ctkit installs (headers and build tools)
KERNEL_BUILD := "scikit-build-core>=0.10" "nanobind>=2.4" "cmeel-eigen>=3.4,<3.5" "cmeel-urdfdom-headers>=1.1" "ninja>=1.11"
# the suite runs on every core (pytest-xdist; PYTEST_ARGS="-n 0" runs it in one process)
PYTEST_ARGS ?=

.PHONY: demo test lint docs gallery bench kernel clean
# one pip at a time into the one virtual environment (make -j would race the installs)
.NOTPARALLEL:

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# $(VENV)/.installed-EXTRA: ctkit with the optional dependencies EXTRA ("runtime": none)
$(VENV)/.installed-%: $(BIN)/python $(SOURCES)
	$(BIN)/python -m pip install --quiet "$(if $(filter runtime,$*),.,.[$*])"
	touch $@

# The compiled kernel, built against the installed Pinocchio (after ctkit, which installs it), with
# no build isolation: the extension must see that very Pinocchio. A failed build is not fatal.
$(VENV)/.installed-kernel: $(KERNEL_SOURCES) pyproject.toml | $(BIN)/python
	@$(BIN)/python -c "import pinocchio" 2>/dev/null || $(BIN)/python -m pip install --quiet .
	@if $(BIN)/python -m pip install --quiet $(KERNEL_BUILD) && \
	    $(BIN)/python -m pip install --quiet --no-build-isolation ./kernel; then \
	    echo "ctkit: the compiled kernel is installed"; touch $@; \
	else \
	    echo "ctkit: the compiled kernel did not build (is a C++ compiler installed?);" \
	         "ctkit runs its Python loops (the next make tries again)"; \
	fi

kernel: $(VENV)/.installed-kernel

demo: $(VENV)/.installed-runtime $(VENV)/.installed-kernel
	$(BIN)/ctkit demo --out ctkit-output

test: $(VENV)/.installed-test $(VENV)/.installed-kernel
	$(BIN)/pytest -n auto $(PYTEST_ARGS)

bench: $(VENV)/.installed-runtime $(VENV)/.installed-kernel
	$(BIN)/ctkit bench --out ctkit-output

lint: $(VENV)/.installed-dev
	$(BIN)/ruff check ctkit robots tests examples benchmarks docs/conf.py docs/make_gallery.py \
	    docs/mathsvg.py
	$(BIN)/ruff format --check ctkit robots tests examples benchmarks docs/conf.py docs/make_gallery.py \
	    docs/mathsvg.py
	$(BIN)/mypy

# The documentation site, offline, warnings as errors: docs/_build/html/index.html.
docs: $(VENV)/.installed-docs
	$(BIN)/sphinx-build -W --keep-going -q -b html docs docs/_build/html

# Re-run every example and refresh the figures of the gallery page (minutes).
gallery: $(VENV)/.installed-runtime $(VENV)/.installed-kernel
	$(BIN)/python docs/make_gallery.py

clean:
	rm -rf $(VENV) build ctkit.egg-info ctkit-output docs/_build .pytest_cache .mypy_cache .ruff_cache \
	    kernel/build
