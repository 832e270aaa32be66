# armlab: two commands for a fresh machine.
#   make reproduce   create .venv, install armlab, write the thesis reproduction to results/
#   make test        install the test extras and run the test suite (all of it) and the linter
#   make test-fast   the same without the tests marked slow (pytest -m "not slow")
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
OUT    ?= results/

.PHONY: reproduce test test-fast bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

reproduce: $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	$(BIN)/armlab reproduce --out $(OUT)

test: $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test]'
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/python -m pytest -q

test-fast: $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test]'
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/python -m pytest -q -m "not slow"

bench: $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	$(BIN)/python benchmarks/single_run.py
	$(BIN)/python benchmarks/batch.py

clean:
	rm -rf $(VENV) results .pytest_cache .cache
