# `make run` and `make test` install whatever is missing into .venv first.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.burrowlab-installed

.PHONY: install run test lint bench campaign clean frontend
FRONTEND_SOURCES := $(wildcard frontend/src/*.js frontend/src/pages/*.js frontend/src/*.css) frontend/index.html \
	frontend/package.json frontend/package-lock.json frontend/vite.config.js

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

# The dashboard: rebuilt when missing or older than its sources. Without npm the API still runs and `/` says
# how to build it.
frontend/dist/index.html: $(FRONTEND_SOURCES)
	@if command -v npm >/dev/null 2>&1; then \
		cd frontend && npm ci --no-audit --no-fund && npm run build; \
	else \
		echo "== npm not found: the dashboard is not built (the API works; / explains how to build it)"; \
	fi

frontend: frontend/dist/index.html

run: install frontend  ## BurrowLab on the simulator in real time, SQLite under ./data, http://127.0.0.1:8000
	$(BIN)/burrowlab serve

test: install frontend  ## ruff, mypy on the pure code, then the whole suite (browser tests included) (migrations checked against the models inside it)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy
	$(BIN)/pytest

bench: install
	$(BIN)/python bench/sim.py
	$(BIN)/python bench/export.py
	$(BIN)/python bench/train.py
	$(BIN)/python bench/planner.py
	$(BIN)/python bench/load.py

campaign: install  ## the paper's 270 trials, headless, into ./out/campaign
	$(BIN)/burrowlab campaign --preset paper --out out/campaign

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache
