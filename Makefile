# uav-mission-planner: the two set-up commands are `make run` and `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
HOST   ?= 127.0.0.1
PORT   ?= 8000

.PHONY: run test lint typecheck bench openapi docs fuzz load clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip >/dev/null

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -e .
	touch $@

$(VENV)/.installed-test: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -e '.[test]'
	touch $(VENV)/.installed $@

run: $(VENV)/.installed
	$(BIN)/python -m service --host $(HOST) --port $(PORT)

lint: $(VENV)/.installed-test
	$(BIN)/ruff check planner_core service tests bench
	$(BIN)/ruff format --check planner_core service tests bench

typecheck: $(VENV)/.installed-test
	$(BIN)/mypy planner_core service

test: lint typecheck
	$(BIN)/python -m pytest -q
	NUMBA_DISABLE_JIT=1 $(BIN)/python -m pytest -q -p no:cacheprovider tests/test_search_kernel.py tests/test_search_kernel_helpers.py tests/test_search.py tests/test_search_ranked.py tests/test_search_paper.py

bench: $(VENV)/.installed-test
	$(BIN)/python -m bench

openapi: $(VENV)/.installed-test
	$(BIN)/python -m service.devtools.openapi_export openapi/openapi.json

docs: $(VENV)/.installed-test
	$(BIN)/python -m service.devtools.docs_render docs
	$(BIN)/python -m service.devtools.architecture docs

# Contract fuzzing (schemathesis), then hostile documents: the bad-input catalogue twice in a
# random order and 400 hypothesis-made hostile bodies, each followed by the full-capacity and
# valid-plan check (tests/test_fuzz_hostile.py; `make test` runs a small bounded version).
fuzz: $(VENV)/.installed-test
	FUZZ_EXAMPLES=2000 $(BIN)/python -m pytest -q tests/test_fuzz_contract.py
	HOSTILE_EXAMPLES=400 HOSTILE_CATALOGUE=100000 HOSTILE_ROUNDS=2 \
		$(BIN)/python -m pytest -q tests/test_fuzz_hostile.py

load: $(VENV)/.installed-test
	$(BIN)/python -m bench.load

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache .hypothesis
