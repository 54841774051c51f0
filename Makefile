# `make run` and `make test` install whatever is missing into .venv first.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.burrowlab-installed

.PHONY: install run test lint bench campaign clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

run: install  ## BurrowLab on the simulator in real time, SQLite under ./data, http://127.0.0.1:8000
	$(BIN)/burrowlab serve

test: install  ## ruff, mypy on the pure code, then the whole suite (migrations checked against the models inside it)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy
	$(BIN)/pytest

bench: install
	$(BIN)/python bench/sim.py
	$(BIN)/python bench/export.py
	$(BIN)/python bench/train.py
	$(BIN)/python bench/planner.py

campaign: install  ## the paper's 270 trials, headless, into ./out/campaign
	$(BIN)/burrowlab campaign --preset paper --out out/campaign

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache
