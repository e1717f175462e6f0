# The README's two commands: `make pipeline` and `make test`. Both set up .venv on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(CURDIR)/$(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: pipeline example test lint offline-lm

# bubblewrap isolates language-model-written feature code (see README, "The sandbox"). Every
# dependency installs from a wheel: nothing here compiles C or C++.
$(STAMP): pyproject.toml
	scripts/ensure-bubblewrap
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --disable-pip-version-check --progress-bar off -e '.[test]'
	touch $(STAMP)

# Opt-in: the SmolLM2 language prior of the offline backend (then set lm.offline.prior: smollm2).
# llama-cpp-python has no wheel, so pip builds it (5-30 minutes). The build is portable (no
# -march=native: a CPU that lists AMX the VM does not enable crashes a native build) and never
# reuses a cached wheel that an earlier machine built for itself.
LLAMA_CMAKE := -DLLAVA_BUILD=OFF -DGGML_NATIVE=OFF -DGGML_AVX=ON -DGGML_AVX2=ON -DGGML_FMA=ON \
  -DGGML_F16C=ON
offline-lm: $(STAMP)
	CMAKE_ARGS="$(LLAMA_CMAKE)" $(BIN)/pip install --disable-pip-version-check --no-cache-dir \
	  --no-binary llama-cpp-python -v -e '.[offline-lm]'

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
