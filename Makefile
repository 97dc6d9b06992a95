# Two commands set up and test everything: `make demo` and `make test`.
PYTHON ?= python3.11
VENV   ?= .venv
PY     := $(VENV)/bin/python
PINSTT := $(VENV)/bin/pinstt
SPECS  := $(wildcard specs/*.yaml)
STAMP  := $(VENV)/.installed
COMPILED := $(VENV)/.compiled

.PHONY: install demo examples report-png test lint format specs-check schema clean

install: $(STAMP) $(COMPILED)

# The constraints file pins torch==2.13.0 (a CPU build here): pip never picks a newer torch.
$(STAMP): pyproject.toml constraints.txt
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "error: $(PYTHON) not found (set PYTHON=...)"; exit 2; }
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	@# setuptools' build backend notes every editable install ("Editable installation. Please be
	@# careful with folders ..."), even with --quiet: that one informational message is filtered.
	PYTHONWARNINGS="ignore:Editable installation" $(PY) -m pip install --quiet -c constraints.txt -e '.[dev]'
	@touch $@

# pinstt's modules compiled to bytecode (__pycache__/, ignored by git), as pip compiles a
# regular install's: an editable install is not, and where PYTHONDONTWRITEBYTECODE is set (this
# project's machines) every `pinstt` command would compile its modules from source again, about
# 0.1 s of a report's 0.8 (docs/report.md). Redone when a module changed, by any target
# below that runs pinstt (every module, -f: 0.4 s). Checked by the source's hash, not its
# time: a module edited since is read from source, even when the edit kept its size within the
# second it was compiled in.
$(COMPILED): $(STAMP) $(shell find pinstt_cli -name '*.py')
	$(PY) -m compileall -q -f --invalidation-mode checked-hash pinstt_cli
	@touch $@

# The paper's first case end to end: train -> verify -> simulate -> report (runs/omnibot-dynamic).
DEMO := runs/omnibot-dynamic
demo: $(COMPILED)
	$(PINSTT) run specs/omnibot-dynamic.yaml --out $(DEMO)
	@echo "open $(abspath $(DEMO)/report.html)"

# Every spec in specs/, one target (and one run folder runs/<stem>) per spec: `make -j examples`.
EXAMPLES := $(patsubst specs/%.yaml,example-%,$(SPECS))
.PHONY: $(EXAMPLES)
examples: $(EXAMPLES)
$(EXAMPLES): example-%: $(COMPILED)
	$(PINSTT) run specs/$*.yaml --out runs/$* --quiet

# Render a report with headless Chromium (Debian: apt-get install chromium) to report.png.
REPORT   ?= $(DEMO)
CHROMIUM ?= $(shell command -v chromium || command -v chromium-browser || command -v google-chrome)
report-png: $(COMPILED)
	@test -f $(REPORT)/report.html || $(MAKE) --no-print-directory demo
	@if [ -z "$(CHROMIUM)" ]; then echo "report-png: skipped, chromium not found"; exit 0; fi; \
	profile=$$(mktemp -d) && trap 'rm -rf "$$profile"' EXIT && \
	timeout 120 $(CHROMIUM) --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
	  --disable-background-networking --disable-component-update --disable-sync \
	  --user-data-dir="$$profile" --screenshot=$(abspath $(REPORT))/report.png \
	  --window-size=1280,4000 file://$(abspath $(REPORT))/report.html >/dev/null 2>&1 && \
	echo "wrote $(REPORT)/report.png"

# Not -q: under -q pytest-xdist has no status line to show and prints "bringing up nodes..."
# twice (when the workers start and when they have collected); at the default verbosity it
# prints "created: N/N workers" and "N workers [M items]" instead. --no-header drops the
# platform and plugin lines that the default verbosity adds.
test: $(COMPILED)
	$(PY) -m pytest -n auto --no-header

# Benchmarks (not tests; minutes): every benchmarks/*.py stage table, then the scale families
# (docs/performance.md). JSON goes to benchmarks/results/. `make bench BENCH_ARGS=--quick`.
BENCH_ARGS ?=
.PHONY: bench
bench: $(COMPILED)
	@set -e; for b in train verify simulate; do \
	  if [ -f benchmarks/$$b.py ]; then echo "== benchmarks/$$b.py"; $(PY) benchmarks/$$b.py; fi; \
	done
	@echo "== benchmarks/scale.py $(BENCH_ARGS)"
	$(PY) benchmarks/scale.py $(BENCH_ARGS)

# ruff, then the layer rule of docs/architecture.md (import-linter contracts in pyproject.toml),
# then: no test asserts a wall-clock time (tools/check_timing_asserts.py); then the branches on
# "is this a fleet" stay within their count (tools/check_fleet_branches.py, docs/architecture.md).
lint: $(STAMP)
	$(VENV)/bin/ruff check pinstt_cli tests benchmarks tools
	$(VENV)/bin/ruff format --check pinstt_cli tests benchmarks tools
	$(VENV)/bin/lint-imports --no-cache
	$(PY) tools/check_timing_asserts.py tests
	$(PY) tools/check_fleet_branches.py pinstt_cli

format: $(STAMP)
	$(VENV)/bin/ruff format pinstt_cli tests benchmarks tools
	$(VENV)/bin/ruff check --fix pinstt_cli tests benchmarks tools

specs-check: $(COMPILED)
	$(PINSTT) validate $(SPECS)

# pinstt_cli/spec/field_docs.py (the schema's descriptions) is generated from docs/spec.md's
# field tables, docs/spec.schema.json from the models and those descriptions; tests fail when
# either is stale.
schema: $(STAMP)
	$(VENV)/bin/python -c "from pinstt_cli.spec.json_schema import field_docs_from_markdown as f, field_docs_module as m; open('pinstt_cli/spec/field_docs.py', 'w').write(m(f(open('docs/spec.md', encoding='utf-8').read())))"
	$(VENV)/bin/ruff format -q pinstt_cli/spec/field_docs.py
	$(PINSTT) schema -o docs/spec.schema.json

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache .hypothesis runs
	find pinstt_cli -name __pycache__ -type d -prune -exec rm -rf {} +
