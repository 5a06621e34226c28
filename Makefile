# Quick start: `make demo` and `make test` (see README.md).
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin

.PHONY: demo test lint bench install install-dev clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip

install: $(BIN)/python
	$(BIN)/python -m pip install -e .

install-dev: $(BIN)/python
	$(BIN)/python -m pip install -e ".[dev]"

demo: install
	$(BIN)/smm map titus_rr --out out/titus_rr

test: install-dev
	$(BIN)/python -m pytest -q

lint: install-dev
	$(BIN)/ruff check smm_dynamics tests benchmarks
	$(BIN)/ruff format --check smm_dynamics tests benchmarks

bench: install
	$(BIN)/smm bench --out benchmarks/results.json

clean:
	rm -rf $(VENV) build *.egg-info
