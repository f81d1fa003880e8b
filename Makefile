# rgsc: the two commands are `make reproduce` and `make test`; `make help` lists the rest.
SHELL := /bin/bash
.DEFAULT_GOAL := help

PYTHON_SYS ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
PROFILE ?= paper
EXTRAS ?= dev,ray,sb3
KERNEL := rgsc
# The run store. quick and paper reuse their committed records (data/runs/<profile>); smoke,
# and FRESH=1 (retrain from scratch, leaving the committed records alone), use runs/<profile>.
# An RGSC_RUNS set in the environment wins.
ifeq ($(FRESH)$(filter smoke,$(PROFILE)),)
RGSC_RUNS ?= data/runs/$(PROFILE)
else
RGSC_RUNS ?= runs/$(PROFILE)
endif
export RGSC_RUNS
# How many notebooks `rgsc report` runs at once; empty: its default (the cores, at most 4).
JOBS ?=
REPORT := $(strip $(PY) -m rgsc report $(if $(JOBS),--jobs $(JOBS)))

.PHONY: help install browser test test-slow lint format reproduce figures figures-committed check-fresh lab sync-notebooks bench bench-quick check-records clean

help: ## Show this help
	@grep -hE '^[a-zA-Z_-]+:.*?## ' $(MAKEFILE_LIST) | \
		awk 'BEGIN {FS = ":.*?## "}; {printf "  \033[36m%-12s\033[0m %s\n", $$1, $$2}'
	@echo "  Variables: PROFILE=smoke|quick|paper (default paper); FRESH=1 retrains from scratch"
	@echo "  into runs/<profile> instead of reusing data/runs/<profile>; RGSC_RUNS=<run store>;"
	@echo "  JOBS=N notebooks at once (default: the cores, at most 4; 1: one after another)"

# The venv is rebuilt whenever pyproject.toml is newer than the stamp.
$(STAMP): pyproject.toml
	@command -v $(PYTHON_SYS) >/dev/null || { echo "need $(PYTHON_SYS) on PATH"; exit 1; }
	test -x $(PY) || $(PYTHON_SYS) -m venv $(VENV)
	$(PY) -m pip install -q -U pip setuptools wheel
	$(PY) -m pip install -q torch==2.13.0
	@# PYTHONWARNINGS: setuptools warns in a block about every editable install (harmless here)
	PYTHONWARNINGS=ignore $(PY) -m pip install -q -e ".[$(EXTRAS)]"
	$(PY) -m ipykernel install --sys-prefix --name $(KERNEL) --display-name "Python (rgsc)" >/dev/null
	@# The C++ update (rgsc/agents/native.py): built once here; without a compiler, Python.
	$(PY) -c "from rgsc.agents import native; raise SystemExit(native.main())"
	touch $(STAMP)

install: $(STAMP) ## Create or refresh .venv from pyproject.toml (and build the C++ update)
	@true

# The browser test (tests/test_browser.py) drives a system Chromium through Selenium; it
# skips, saying why, where neither is installed.
SUDO := $(if $(filter 0,$(shell id -u)),,sudo)
browser: ## Install headless Chromium and chromedriver (Debian or Ubuntu) for the browser test
	@if command -v chromedriver >/dev/null && { command -v chromium || command -v chromium-browser; } >/dev/null; then \
		echo "Chromium and chromedriver are installed"; \
	elif command -v apt-get >/dev/null; then \
		$(SUDO) apt-get update -q && \
		$(SUDO) env DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium chromium-driver; \
	else echo "no apt-get here: install Chromium and chromedriver yourself"; exit 1; fi

lint: $(STAMP) ## Run ruff (lint + format check) and the import layers (lint-imports)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/lint-imports --no-cache

format: $(STAMP) ## Apply ruff fixes and formatting
	$(VENV)/bin/ruff check --fix .
	$(VENV)/bin/ruff format .

test: $(STAMP) lint ## Run ruff, lint-imports and the test suite (slow checks excluded)
	$(PY) -m pytest -q

test-slow: $(STAMP) ## Run only the long checks (marker `slow`)
	$(PY) -m pytest -q -m slow

# What `make reproduce` trains is what PROFILE's store lacks of the budget study and the
# paper's experiments (nothing, for the committed quick and paper stores), and the SB3 study
# (notebook 10) and learner check (notebook 13) for smoke and quick. At paper size those two
# train for hours, so they are asked for by name (`rgsc run sb3 --profile paper`,
# `rgsc run learner_check --profile paper`, or STUDIES=1). The reports never train.
STUDIES ?= $(if $(filter paper,$(PROFILE)),,1)
reproduce: $(STAMP) ## Train what PROFILE's store lacks (budget study, experiments), then every notebook, HTML report and RESULTS.md
	$(PY) -m rgsc run budgets --profile $(PROFILE)
	$(PY) -m rgsc run all --profile $(PROFILE)
	$(if $(STUDIES),$(PY) -m rgsc run sb3 --profile $(PROFILE),@echo "sb3 [$(PROFILE)]: not trained by make reproduce (hours): rgsc run sb3 --profile $(PROFILE)")
	$(if $(STUDIES),$(PY) -m rgsc run learner_check --profile $(PROFILE),@echo "learner_check [$(PROFILE)]: not trained by make reproduce (hours): rgsc run learner_check --profile $(PROFILE)")
	$(REPORT) --profile $(PROFILE)

figures: $(STAMP) ## Re-run the notebooks from the run store, without training (tables, figures, HTML, RESULTS.md)
	$(REPORT) --profile $(PROFILE)

figures-committed: $(STAMP) ## Like figures, from the records committed at HEAD only (while a sweep writes more)
	rm -rf build/committed && mkdir -p build/committed
	git archive HEAD data/runs/$(PROFILE) | tar -x -C build/committed
	RGSC_RUNS=build/committed/data/runs/$(PROFILE) $(REPORT) --profile $(PROFILE)

check-fresh: ## Clone HEAD into a temporary folder, run `make figures` there, and compare its outputs with HEAD's byte for byte
	scripts/check_fresh_clone.sh $(PROFILE)

lab: $(STAMP) ## Open JupyterLab on the notebooks (kernel "rgsc"), serving the whole repository
	@# Served from the root, so RESULTS.md, reports/ and figures/ open from the file browser.
	@# Root (Docker, CI machines) needs --allow-root, which Jupyter refuses to assume.
	$(VENV)/bin/jupyter lab --ServerApp.root_dir=. --LabApp.default_url=/lab/tree/notebooks \
		$(if $(filter 0,$(shell id -u)),--allow-root)

# Each notebook is a pair (notebooks/jupytext.toml): the .ipynb papermill runs and the .py
# reviewed. JupyterLab saves both; after an edit to either elsewhere, this copies the cells of
# the newer into the other (the tests and `rgsc report` refuse a pair that differs).
sync-notebooks: $(STAMP) ## Sync each notebooks/*.py with its .ipynb (jupytext), after editing one outside JupyterLab
	$(VENV)/bin/jupytext --sync notebooks/*.ipynb

bench: $(STAMP) ## Benchmark against Stable-Baselines3 (installs the bench extra; ~15 min here)
	$(PY) -m pip install -q -e ".[bench]" torch==2.13.0
	$(PY) -m benchmarks.bench --size full --repeats 3

bench-quick: $(STAMP) ## Time the whole quick profile from an empty store, check records (24–40 min here)
	$(PY) benchmarks/quick_wallclock.py

check-records: $(STAMP) ## Replay the start of one committed record of each kind made on this CPU (or MACHINE=<label>), bit for bit (~5 min)
	$(PY) benchmarks/replay_records.py --reference data/runs/$(PROFILE) $(if $(MACHINE),--machine "$(MACHINE)")

clean: ## Remove build outputs (keeps the run store)
	rm -rf build reports .pytest_cache .ruff_cache .import_linter_cache
