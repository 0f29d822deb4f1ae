# Two entry points, both from a fresh clone with nothing but Python 3.11:
#   make demo   creates .venv, installs, runs the main job
#   make test   creates .venv, installs, runs the linter, the type checker and the test suite
PYTHON ?= $(shell command -v python3.11 2>/dev/null || command -v python3)
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: install demo test lint format clean

$(STAMP): pyproject.toml scripts/install_torch.sh
	$(PYTHON) -c 'import sys; assert sys.version_info >= (3, 11), "Python >= 3.11 is needed"'
	$(PYTHON) -m venv $(VENV)
	sh scripts/install_torch.sh $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[dev,hifi,zoo,marl,tune,cluster]"
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/wsis reproduce --quick --out runs/reproduce-quick

test: $(STAMP)
	$(BIN)/ruff check sb3_wsis tests benchmarks scripts examples
	$(BIN)/ruff format --check sb3_wsis tests benchmarks scripts examples
	$(BIN)/mypy sb3_wsis
	$(BIN)/python -m pytest -q

lint: $(STAMP)
	$(BIN)/ruff check sb3_wsis tests benchmarks scripts examples

format: $(STAMP)
	$(BIN)/ruff format sb3_wsis tests benchmarks scripts examples
	$(BIN)/ruff check --fix sb3_wsis tests benchmarks scripts examples

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .ruff_cache .mypy_cache
