# The README's two commands: `make pipeline` and `make test`. Both set up .venv on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(CURDIR)/$(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: pipeline example test lint

# bubblewrap isolates language-model-written feature code (see README, "The sandbox").
$(STAMP): pyproject.toml
	scripts/ensure-bubblewrap
	$(PYTHON) -m venv $(VENV)
	CMAKE_ARGS="-DLLAVA_BUILD=OFF" $(BIN)/pip install --quiet --disable-pip-version-check \
	  -e '.[test,offline-lm]'
	touch $(STAMP)

# The offline pipeline: DVC runs every stage whose inputs changed (all of them the first time).
pipeline: $(STAMP)
	DVC=$(BIN)/dvc scripts/offline-plots-template
	PATH="$(BIN):$$PATH" $(BIN)/dvc repro

# ALGAE on the shipped Spot recording: import-demos, the loop (demo-rank validation), a summary.
example: $(STAMP)
	PATH="$(BIN):$$PATH" $(BIN)/dvc repro data/examples/spot_kitchen/dvc.yaml

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

test: lint
	PATH="$(BIN):$$PATH" $(BIN)/pytest
