# Two commands set up and test everything: `make demo` and `make test`.
PYTHON ?= python3.11
VENV   ?= .venv
PY     := $(VENV)/bin/python
PINSTT := $(VENV)/bin/pinstt
SPECS  := $(wildcard specs/*.yaml)
STAMP  := $(VENV)/.installed

.PHONY: install demo test lint format specs-check schema clean

install: $(STAMP)

# The constraints file pins torch==2.13.0 (a CPU build here): pip never picks a newer torch.
$(STAMP): pyproject.toml constraints.txt
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "error: $(PYTHON) not found (set PYTHON=...)"; exit 2; }
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -c constraints.txt -e '.[dev]'
	@touch $@

demo: $(STAMP)
	$(PINSTT) validate $(SPECS)

test: $(STAMP)
	$(PY) -m pytest -q

lint: $(STAMP)
	$(VENV)/bin/ruff check pinstt_cli tests benchmarks
	$(VENV)/bin/ruff format --check pinstt_cli tests benchmarks

format: $(STAMP)
	$(VENV)/bin/ruff format pinstt_cli tests benchmarks
	$(VENV)/bin/ruff check --fix pinstt_cli tests benchmarks

specs-check: $(STAMP)
	$(PINSTT) validate $(SPECS)

# docs/spec.schema.json is generated; tests/test_schema.py fails when it is stale.
schema: $(STAMP)
	$(PINSTT) schema -o docs/spec.schema.json

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache .hypothesis runs
