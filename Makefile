# The two commands of the README: `make demo` and `make test`. Each builds .venv from nothing.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-dev

.PHONY: demo test lint format bench analysis docs clean

# Every step says what it does before it starts (no silent wait on a fresh clone): pip shows
# its progress, and `colony warm-up` compiles the numba kernels here, where setup is expected,
# rather than in the first run's first step.
$(BIN)/python:
	@echo "creating $(VENV), a Python virtual environment, and upgrading its pip ..."
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: $(BIN)/python pyproject.toml
	@echo "installing colony and its dependencies into $(VENV) (pip) ..."
	$(BIN)/pip install --progress-bar on -e .
	$(BIN)/colony warm-up
	touch $@

# The tests also smoke-test the bench, whose speed reference (pyvisgraph) is the bench extra.
$(STAMP): $(BIN)/python pyproject.toml
	@echo "installing colony with its dev and bench extras into $(VENV) (pip) ..."
	$(BIN)/pip install --progress-bar on -e '.[dev,bench]'
	$(BIN)/colony warm-up
	touch $@ $(VENV)/.installed

# The browser test drives Debian's Chromium (never a downloaded browser build).
CHROMIUM := /usr/bin/chromium
$(CHROMIUM):
	apt-get update -qq
	DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium

demo: $(VENV)/.installed
	$(BIN)/colony run scenarios/quickstart.toml

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

format: $(STAMP)
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

test: lint $(CHROMIUM)
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python -m benchmarks

# The notebooks of analysis/ at full size: HTML and PNG into results/analysis/.
analysis: $(STAMP)
	$(BIN)/python -m analysis --size full --out results/analysis

# The pictures the README shows, regenerated from the scenarios.
docs: $(VENV)/.installed
	for f in figure2a figure2b figure2c; do \
		$(BIN)/colony terrain scenarios/$$f.toml --png docs/$$f.png || exit 1; done
	$(BIN)/colony terrain scenarios/figure2b.toml --construction --png docs/construction.png
	$(BIN)/python tools/make_docs_figures.py --out docs

clean:
	rm -rf $(VENV) results .pytest_cache .hypothesis
