# Quick start: `make demo` and `make test` (see README.md).
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin

.PHONY: demo test lint bench docs gallery install install-dev clean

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
	$(BIN)/ruff check smm_dynamics tests benchmarks examples tools docs/gallery
	$(BIN)/ruff format --check smm_dynamics tests benchmarks examples tools docs/gallery

bench: install
	$(BIN)/smm bench --out benchmarks/results.json

docs: $(BIN)/python
	$(BIN)/python -m pip install -e ".[docs]"
	$(BIN)/python tools/gen_api_pages.py --check
	$(BIN)/mkdocs build --strict --site-dir site

# re-runs every scenario (minutes) and rewrites docs/gallery/ (pages and figures)
gallery: install
	MPLBACKEND=Agg $(BIN)/python docs/gallery/make_gallery.py

clean:
	rm -rf $(VENV) build *.egg-info site
