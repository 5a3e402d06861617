# kanegen: `make run` does the main job (minutes), `make test` runs the tests.
# Both create the virtual environment .venv from pyproject.toml on first use.
# The commands' output also goes to out/run.log (progress as plain lines there).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
LOG := out/run.log
SHELL := /bin/bash
.SHELLFLAGS := -o pipefail -c
# The representative sample `make run` times (the full comparison is `make bench`): the
# paper's planar arm, the 7-joint panda and the 16-joint allegro_hand tree; M(q), inverse
# and forward dynamics; the generated C against Pinocchio (C++ and Python) and the
# numeric path (CasADi's backends: `make bench`), 3 repeats. Pinocchio's C++ loop of these
# three alone is compiled once per machine (about 5 minutes) unless the loop of every
# function is cached. `--controllers`: the closed-loop cost of each control law (C kernel).
SAMPLE := --robot planar2 --robot panda --robot allegro_hand --robot solo12 --function mass_matrix \
	--function inverse_dynamics --function forward_dynamics --backend jinja-c \
	--backend pinocchio-cpp --backend pinocchio --backend numeric --repeats 3 --no-generation \
	--controllers

.PHONY: run test derive generate generate-sources bench bench-sample paper lint docs clean log

# Generate every shipped robot's sources (each package compiles on its first import; the
# sample's and the paper's do here), time the sample, run the paper's experiment.
run: log generate-sources bench-sample paper
	@echo "make run: done; results in out/ (bench_sample.md, paper/), log $(LOG)"

log:
	@mkdir -p out && : > $(LOG)

$(STAMP): pyproject.toml setup.py
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e ".[test]"
	touch $(STAMP)

derive: $(STAMP)
	$(BIN)/kanegen derive

# Regenerate generated/<robot>/ for every shipped robot (checked in; a test checks it).
generate: $(STAMP)
	@mkdir -p out
	$(BIN)/kanegen generate 2>&1 | tee -a $(LOG)

generate-sources: $(STAMP)
	@mkdir -p out
	$(BIN)/kanegen generate --no-compile 2>&1 | tee -a $(LOG)

# Time every backend (each checked against the numeric path first) on every shipped robot
# and function: the full comparison (an hour or more on a small machine). Results are
# written as each robot finishes.
bench: $(STAMP)
	@mkdir -p out
	$(BIN)/kanegen bench --json out/bench.json --markdown out/bench.md 2>&1 | tee -a $(LOG)

# The sample of `make run` (SAMPLE above), the same tables.
bench-sample: $(STAMP)
	@mkdir -p out
	$(BIN)/kanegen bench $(SAMPLE) --json out/bench_sample.json \
		--markdown out/bench_sample.md 2>&1 | tee -a $(LOG)

# The paper's section 4 experiment: Table 1, Figs. 3-5 and a settling sweep (docs/paper.md).
paper: $(STAMP)
	@mkdir -p out
	$(BIN)/kanegen paper --out out/paper 2>&1 | tee -a $(LOG)

test: $(STAMP)
	$(BIN)/python -m pytest -q -n 2 --dist loadgroup --durations=25

lint: $(STAMP)
	$(BIN)/ruff check codegen sim tests

# The documentation site (mkdocs.yml, docs/) into site/; strict: any warning fails
# (NO_MKDOCS_2_WARNING silences Material's end-of-life banner, which is no build warning).
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/python -m mkdocs build --strict --site-dir site

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache
