# Two entry points (see README): `make demo` and `make test`. Both create .venv on first use.
# torch==2.13.0 is installed first, alone: that is the CPU build on this machine's disk, and
# installing it before the rest keeps pip from resolving a multi-GB CUDA build.
# `make test` first checks the import layers (import-linter contracts in pyproject.toml).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup demo test bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet torch==2.13.0
	$(BIN)/pip install --quiet -e '.[dev]'
	touch $(STAMP)

setup: $(STAMP)

demo: $(STAMP)
	$(BIN)/harness run tio

test: $(STAMP)
	$(BIN)/lint-imports --no-cache
	$(BIN)/python -m pytest -q -n 2 --dist loadfile

bench: $(STAMP)
	$(BIN)/python bench/model_speed.py

clean:
	rm -rf $(VENV) runs .pytest_cache
