# kanegen: `make run` does the main job, `make test` runs the tests.
# Both create the virtual environment .venv from pyproject.toml on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test derive generate lint clean

run: generate

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e ".[test]"
	touch $(STAMP)

derive: $(STAMP)
	$(BIN)/kanegen derive

# Regenerate generated/<robot>/ for every shipped robot (checked in; a test checks it).
generate: $(STAMP)
	$(BIN)/kanegen generate

test: $(STAMP)
	$(BIN)/python -m pytest -q -n 2

lint: $(STAMP)
	$(BIN)/ruff check codegen sim tests

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache
