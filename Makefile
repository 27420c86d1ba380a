# Two entry points, both from a fresh clone with only Python 3.11+ and make:
#   make run   set up .venv and run the main job (paper scenario, four TDPC presets)
#   make test  set up .venv with the test extras and run the whole suite
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin

.PHONY: run test lint bench clean clean-cache

$(BIN)/python:
	@$(PYTHON) -c 'import sys; sys.exit(sys.version_info < (3, 11))' || \
	  { echo "telepass needs Python 3.11 or newer ($(PYTHON) is older)"; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

$(VENV)/.installed: $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install -q -e .
	touch $@

$(VENV)/.installed-test: $(VENV)/.installed
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $@

run: $(VENV)/.installed
	$(BIN)/telepass run

test: $(VENV)/.installed-test
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/python -m pytest

lint: $(VENV)/.installed-test
	$(BIN)/ruff check src tests benchmarks

bench: $(VENV)/.installed
	$(BIN)/python benchmarks/bench_simulate.py

clean: clean-cache
	rm -rf $(VENV) telepass-out

# Compiled code is cached per hash of its sources (src/telepass/sim/cachekey.py), so an edit
# is always compiled: this frees the directories of older sources (and numba's own
# per-file caches, as the tests' reference kernel has).
clean-cache:
	rm -rf src/telepass/__pycache__/telepass-numba-* "$${XDG_CACHE_HOME:-$$HOME/.cache}/telepass"
	find src tests -name '*.nbi' -delete -o -name '*.nbc' -delete
