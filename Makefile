# Two commands do all the set-up on a fresh clone:
#   make results   venv + the run lock, then the default campaign and its HTML report
#   make test      venv + the run and test locks, then the test suite
# make docs builds the documentation site (site/) with warnings as errors.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin

.PHONY: results test docs bench clean

# The run install: requirements.lock only (no test or docs tools).
$(VENV)/.installed: requirements.lock pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -r requirements.lock
	$(BIN)/python -m pip install -q --no-deps -e .
	touch $@

$(VENV)/.installed-test: $(VENV)/.installed requirements-test.lock
	$(BIN)/python -m pip install -q -r requirements.lock -r requirements-test.lock
	touch $@

$(VENV)/.installed-docs: $(VENV)/.installed requirements-docs.lock
	$(BIN)/python -m pip install -q -r requirements.lock -r requirements-docs.lock
	touch $@

results: $(VENV)/.installed
	$(BIN)/snakemake -j2
	$(BIN)/snakemake --report results/quick/report.html

test: $(VENV)/.installed-test
	$(BIN)/python -m pytest -q

docs: $(VENV)/.installed-docs
	$(BIN)/python -m mkdocs build --strict

# The throughput grid, its JSON lines kept for the docs' Performance tables (benchmarks/table.py).
bench: $(VENV)/.installed
	mkdir -p results/benchmarks
	$(BIN)/python benchmarks/throughput.py | tee results/benchmarks/throughput.jsonl

clean:
	rm -rf results logs .snakemake site
