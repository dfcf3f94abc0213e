# Two entry points (see README): `make demo` and `make test`. Both create .venv on first use.
# `make test-fast` is the fast tier (no test marked `slow`: no regression suite, no wheel, no long run);
# `make test` runs every tier. `make results` renders docs/results/*.md from their JSON.
# torch==2.13.0 is installed first, alone: that is the CPU build on this machine's disk, and
# installing it before the rest keeps pip from resolving a multi-GB CUDA build.
# Every install is constrained to constraints.txt: the versions CI tested (`make constraints` rewrites it).
# `make test` first checks the import layers (import-linter contracts in pyproject.toml), then runs
# the suite; the regression suite runs twice inside it, plainly (tests/test_regress_default.py) and
# with OpenCV's AVX2/FMA3 paths off (tests/test_regress_cross_cpu.py), first, one on each worker
# (tests/conftest.py orders them; --no-loadscope-reorder keeps that order).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup demo test test-fast results bench clean constraints

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -c constraints.txt torch==2.13.0
	$(BIN)/pip install --quiet -c constraints.txt -e '.[dev]'
	touch $(STAMP)

setup: $(STAMP)

demo: $(STAMP)
	$(BIN)/harness run tio

PYTEST := $(BIN)/python -m pytest -q -n 2 --dist loadfile --no-loadscope-reorder --durations=25

test: $(STAMP)
	$(BIN)/lint-imports --no-cache
	$(PYTEST)

test-fast: $(STAMP)
	$(BIN)/lint-imports --no-cache
	$(PYTEST) -m "not slow"

results: $(STAMP)
	$(BIN)/python bench/report.py

bench: $(STAMP)
	$(BIN)/python bench/model_speed.py

clean:
	rm -rf $(VENV) runs .pytest_cache

constraints: $(STAMP)
	{ sed -n '1,/^# deliberate upgrade/p' constraints.txt; $(BIN)/pip freeze --exclude-editable | sed 's/^torch==\(.*\)+cpu$$/torch==\1/'; } > constraints.txt.tmp
	mv constraints.txt.tmp constraints.txt
