# drinklib: two commands on a fresh machine — `make demo` and `make test` (Python 3.11 and make).
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
OUT ?= outputs/demo
UE_ADL_REPO ?= https://github.com/MiaH-kin/UE_ADLdatabase.git
# Debian's Chromium drives kaleido (PNG export) and the browser / meshcat screenshot tests.
CHROMIUM_PKG := chromium

.PHONY: demo test lab figures data chromium clean-venv

$(STAMP): requirements.txt pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r requirements.txt
	$(PY) -m pip install --quiet --no-deps -e .
	touch $(STAMP)

## chromium: install Debian chromium when it is missing (as root; otherwise print the command)
chromium:
	@if command -v chromium >/dev/null 2>&1; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "installing Debian $(CHROMIUM_PKG) (PNG export and browser tests need it)"; \
	    DEBIAN_FRONTEND=noninteractive apt-get update -qq && \
	    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(CHROMIUM_PKG) >/dev/null; \
	else \
	    echo "chromium is missing; PNG export and the browser tests skip without it. Install it with:"; \
	    echo "    sudo apt-get install -y $(CHROMIUM_PKG)"; \
	fi

## demo: the end-to-end pipeline on the embedded synthetic protocol (no download)
demo: $(STAMP) chromium
	$(VENV)/bin/drinklib demo --out $(OUT)

## test: the lint first (ruff check and ruff format --check, config in pyproject.toml; the target
## fails when the tree is not clean), then the whole test suite on every core (TEST_WORKERS=N for
## N; 0 for one process; tests/conftest.py groups the tests into work units, heaviest first),
## the ten slowest tests listed at the end; real-data tests skip (reason printed) when no UE-ADL
## data is found
TEST_WORKERS ?= auto
test: $(STAMP) chromium
	$(VENV)/bin/ruff check drinklib tests benchmarks notebooks
	$(VENV)/bin/ruff format --check drinklib tests benchmarks notebooks
	$(VENV)/bin/pytest -q -n $(TEST_WORKERS) --dist loadgroup --no-loadscope-reorder --durations=10 tests

## data: clone the public UE-ADL database into data/ue-adl (git-ignored; needs network)
data:
	@if [ -f data/ue-adl/ADLinfo.xlsx ]; then echo "data/ue-adl already there"; \
	else mkdir -p data && git clone --depth 1 $(UE_ADL_REPO) data/ue-adl; fi

## lab: JupyterLab on notebooks/ (127.0.0.1 only; the .ipynb are made from the paired .py files)
lab: $(STAMP)
	$(VENV)/bin/jupytext --sync notebooks/*.py >/dev/null
	$(VENV)/bin/jupyter lab --ip=127.0.0.1 --notebook-dir=notebooks $(if $(filter 0,$(shell id -u)),--allow-root)

## figures: regenerate every figure (PNG at 2x + SVG + HTML). Default: a run trained on the
## SYNTHETIC protocol, written to outputs/figures/ (the committed figures/ stay as they are).
## With RUN=..., into figures/ (FIGURES_OUT overrides either). The committed figures come from
## real UE-ADL runs, the seed-0 runs of the README's cross-validation (4 participant folds):
##   drinklib preprocess --source ue-adl --input ../shared/data/ue-adl --out outputs/final/ue_adl.npz
##   drinklib crossval --data outputs/final/ue_adl.npz --out outputs/final/crossval --folds 4 --seeds 2 --select-texture
##   make figures RUN=outputs/final/crossval/runs/m0/fold1_s0 DATA=outputs/final/ue_adl.npz \
##       RESULTS_RUNS='outputs/final/crossval/runs/m0/fold*_s0' CROSSVAL=outputs/final/crossval/crossval.json
RUN ?=
DATA ?= outputs/ue_adl.npz
RESULTS_RUNS ?=
RESULTS_DATA ?= $(DATA)
CROSSVAL ?=
FIGURES_OUT ?= $(if $(RUN),figures,outputs/figures)
figures: $(STAMP) chromium
	$(VENV)/bin/drinklib figures --out $(FIGURES_OUT) $(if $(RUN),--run $(RUN) --data $(DATA)) \
	    $(if $(RESULTS_RUNS),--results-runs '$(RESULTS_RUNS)' --results-data $(RESULTS_DATA)) \
	    $(if $(CROSSVAL),--crossval $(CROSSVAL))

clean-venv:
	rm -rf $(VENV)
