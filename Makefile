# make demo: set up .venv and run the paper's study (experiments/paper.yaml).  make test: set up .venv
# (and the system chromium the browser test drives) and run the tests.
PYTHON ?= python3.11
VENV ?= .venv
BIN := $(VENV)/bin
KARATECLUB := karateclub==1.3.3

.PHONY: demo test setup chromium clean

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

test: setup chromium
	$(BIN)/python -m pytest -q

clean:
	rm -rf $(VENV) runs
