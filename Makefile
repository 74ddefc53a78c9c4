# make demo: set up .venv and run the paper's study (experiments/paper.yaml).  make test: set up .venv and run the tests.
PYTHON ?= python3.11
VENV ?= .venv
BIN := $(VENV)/bin
KARATECLUB := karateclub==1.3.3

.PHONY: demo test setup clean

setup: $(VENV)/.installed

# Re-run the install whenever pyproject.toml changes.
$(VENV)/.installed: pyproject.toml Makefile
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	$(BIN)/python -m pip install --quiet --no-deps $(KARATECLUB)
	$(BIN)/python -c "from karateclub import Graph2Vec"
	touch $@

demo: setup
	$(BIN)/xar run experiments/paper.yaml --out runs/paper

test: setup
	$(BIN)/python -m pytest -q

clean:
	rm -rf $(VENV) runs
