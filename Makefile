# The README's two commands: `make pipeline` and `make test`. Both set up .venv on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(CURDIR)/$(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: pipeline test lint

# bubblewrap isolates language-model-written feature code (see README, "The sandbox").
$(STAMP): pyproject.toml
	@command -v bwrap >/dev/null || { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null \
	  && apt-get install -y -q bubblewrap >/dev/null; } || { echo "Install bubblewrap (bwrap) first," \
	  "e.g. sudo apt-get install bubblewrap; or set sandbox.isolation: process in params.yaml"; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --disable-pip-version-check -e '.[test]'
	touch $(STAMP)

# The offline pipeline: DVC runs every stage whose inputs changed (all of them the first time).
pipeline: $(STAMP)
	PATH="$(BIN):$$PATH" $(BIN)/dvc repro

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

test: lint
	PATH="$(BIN):$$PATH" $(BIN)/pytest
