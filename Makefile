# make demo: set up .venv and run the paper's study (experiments/paper.yaml).  make check: set up
# .venv, lint (ruff) and run the fast tests (those not marked slow: under a unit).  make test: set
# up .venv (and the system chromium the browser tests drive), lint and run every test (what CI
# runs, through .ci/run).
PYTHON ?= python3.11
VENV ?= .venv
BIN := $(VENV)/bin
KARATECLUB := karateclub==1.3.3

.PHONY: demo check test lint setup chromium clean

setup: $(VENV)/.installed

# Re-run the install whenever pyproject.toml changes.
$(VENV)/.installed: pyproject.toml Makefile
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	$(BIN)/python -m pip install --quiet --no-deps $(KARATECLUB)
	$(BIN)/python -c "from karateclub import Graph2Vec"
	touch $@

# tests/*/test_browser.py drive the system Chromium through Playwright (`playwright install`
# would download browsers of its own). Installed with apt-get where that can be done: Debian, root.
chromium:
	@command -v chromium >/dev/null || { \
	  if command -v apt-get >/dev/null && [ "$$(id -u)" = 0 ]; then \
	    apt-get update && apt-get install -y --no-install-recommends chromium; \
	  else \
	    echo "note: no chromium on PATH and no apt-get as root to install it; install Chromium" \
	         "(Debian: apt-get install chromium) or the browser tests (tests/*/test_browser.py) fail"; \
	  fi; }

demo: setup
	$(BIN)/xar run experiments/paper.yaml --out runs/paper

# The linted folders; the rules are pyproject.toml's [tool.ruff].
LINTED := xar_pipeline tests benchmarks docs

lint: setup
	$(BIN)/ruff check $(LINTED)

check: setup lint
	$(BIN)/python -m pytest -q -m "not slow"

test: setup chromium lint
	$(BIN)/python -m pytest -q

clean:
	rm -rf $(VENV) runs
