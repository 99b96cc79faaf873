# Quick start (see README.md):  make reproduce   |   make test
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp

.PHONY: setup reproduce test test-slow lint bench multiverse clean-cache

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $(STAMP)

setup: $(STAMP)

# The main job: everything the reports/ folder shows, regenerated from problems/ and data/.
reproduce: $(STAMP)
	$(BIN)/cogmodel gallery
	$(BIN)/cogmodel stability --out reports
	$(BIN)/cogmodel reproduce

# The default test run (slow tests excluded; CI runs exactly this via .ci/run).
test: $(STAMP)
	$(BIN)/ruff check cogmodel tests benchmarks analyses
	$(BIN)/python -m pytest

test-slow: $(STAMP)
	$(BIN)/python -m pytest -m slow

lint: $(STAMP)
	$(BIN)/ruff format --check cogmodel tests benchmarks analyses
	$(BIN)/ruff check cogmodel tests benchmarks analyses

# The specification curve over the paper's open choices (long: see README).
multiverse: $(STAMP)
	nice -n 10 $(BIN)/cogmodel multiverse --jobs 2

bench: $(STAMP)
	for b in benchmarks/bench_*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean-cache:
	rm -rf .cache/cogmodel
