# kanegen: `make run` does the main job, `make test` runs the tests.
# Both create the virtual environment .venv from pyproject.toml on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test derive generate bench paper lint docs clean

run: generate bench paper

$(STAMP): pyproject.toml setup.py
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e ".[test]"
	touch $(STAMP)

derive: $(STAMP)
	$(BIN)/kanegen derive

# Regenerate generated/<robot>/ for every shipped robot (checked in; a test checks it).
generate: $(STAMP)
	$(BIN)/kanegen generate

# Time every backend (each checked against the numeric path first) on the shipped robots.
bench: $(STAMP)
	$(BIN)/kanegen bench --json out/bench.json --markdown out/bench.md

# The paper's section 4 experiment: Table 1, Figs. 3-5 and a settling sweep (docs/paper.md).
paper: $(STAMP)
	$(BIN)/kanegen paper --out out/paper

test: $(STAMP)
	$(BIN)/python -m pytest -q -n 2

lint: $(STAMP)
	$(BIN)/ruff check codegen sim tests

# The documentation site (mkdocs.yml, docs/) into site/; strict: any warning fails
# (NO_MKDOCS_2_WARNING silences Material's end-of-life banner, which is no build warning).
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/python -m mkdocs build --strict --site-dir site

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache
