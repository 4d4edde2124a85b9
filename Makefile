# The two commands of the README: `make run` and `make test`.
# Both create the virtual environment on first use and install the project into it.
# Each step says what it does first: on a fresh machine the first one takes a while.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: run test bench clean

$(STAMP): pyproject.toml
	@echo "make: creating the virtual environment $(VENV) (first use, or pyproject.toml changed)"
	$(PYTHON) -m venv $(VENV)
	@echo "make: updating pip in $(VENV)"
	$(PY) -m pip install --quiet --upgrade pip
	@echo "make: installing djsm-robot and its test tools into $(VENV) (up to a minute on a fresh machine)"
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)
	@echo "make: $(VENV) is ready"

run: $(STAMP)
	@echo "make: djsm run: train by reinforcement, evaluate, print the knowledge base"
	$(VENV)/bin/djsm run

test: $(STAMP)
	@echo "make: running the test suite (several minutes)"
	$(PY) -m pytest -q

bench: $(STAMP)
	@echo "make: djsm bench: measuring the speed figures, then rewriting docs/bench.json and the README block"
	$(VENV)/bin/djsm bench --json docs/bench.json --readme README.md

clean:
	rm -rf $(VENV) build *.egg-info
