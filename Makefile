# Two commands do all the set-up on a fresh clone:
#   make results   venv + pinned install, then the default campaign and its HTML report
#   make test      venv + pinned install, then the test suite
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin

.PHONY: results test bench verify clean

$(VENV)/.installed: requirements.lock pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -r requirements.lock
	$(BIN)/python -m pip install -q --no-deps -e .
	touch $@

results: $(VENV)/.installed
	$(BIN)/snakemake -j2
	$(BIN)/snakemake --report results/quick/report.html

test: $(VENV)/.installed
	$(BIN)/python -m pytest -q

bench: $(VENV)/.installed
	$(BIN)/python benchmarks/throughput.py

clean:
	rm -rf results logs .snakemake
