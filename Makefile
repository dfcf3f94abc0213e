# Two entry points (see README): `make demo` and `make test`. Both create .venv on first use.
# torch==2.13.0 is installed first, alone: that is the CPU build on this machine's disk, and
# installing it before the rest keeps pip from resolving a multi-GB CUDA build.
# Every install is constrained to constraints.txt: the versions CI tested (`make constraints` rewrites it).
# `make test` first checks the import layers (import-linter contracts in pyproject.toml), runs the
# suite, then the regression suite again with OpenCV's AVX2/FMA3 paths off (what another CPU does)
# inside pytest (tests/test_regress_cross_cpu.py).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup demo test bench clean constraints

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -c constraints.txt torch==2.13.0
	$(BIN)/pip install --quiet -c constraints.txt -e '.[dev]'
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

constraints: $(STAMP)
	{ sed -n '1,/^# deliberate upgrade/p' constraints.txt; $(BIN)/pip freeze --exclude-editable | sed 's/^torch==\(.*\)+cpu$$/torch==\1/'; } > constraints.txt.tmp
	mv constraints.txt.tmp constraints.txt
