# The two commands of the README:  make book  (set up + build the HTML book)  and  make test  (every test).
# Both create the virtual environment .venv from requirements.txt on first use.
# make check is a contributor's quick loop: the linter and the package tests not marked slow, spread over the cores;
# a test marked with why it is slow (pyproject.toml's markers: install, cluster, paper, subprocess, budget, browser)
# is left to make test.  The ten slowest of the quick tests are listed at the end.
QUICK := not (slow or install or cluster or paper or subprocess or budget or browser)
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.lagpair-installed
export PYDEVD_DISABLE_FILE_VALIDATION := 1

LINT_PATHS := lagpair tests benchmarks tools book/_ext

.PHONY: book test check lint test-package test-notebooks test-book lab bench execute paper clean

$(STAMP): requirements.txt pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet -r requirements.txt
	$(BIN)/python -m pip install --quiet --no-deps -e .
	touch $(STAMP)

book: $(STAMP)
	$(BIN)/jupyter-book build .
	@echo "open _build/html/index.html"

test: lint test-package test-notebooks test-book

check: lint
	$(BIN)/python -m pytest tests -q -p no:cacheprovider -m "$(QUICK)" -n auto --durations=10

lint: $(STAMP)
	$(BIN)/ruff check $(LINT_PATHS)

test-package: $(STAMP)
	$(BIN)/python -m pytest tests -q -p no:cacheprovider

test-notebooks: $(STAMP)
	$(BIN)/python -m pytest --nbval-lax --nbval-cell-timeout=600 --nbval-sanitize-with book/nbval_sanitize.cfg -p no:cacheprovider book/ -q

# each chapter is executed once in make test: by nbval (test-notebooks); the strict build renders the stored
# outputs (execution off), which tests/test_notebook_text.py requires to be present in every chapter
test-book: $(STAMP)
	rm -rf _build
	mkdir -p _build
	sed -e 's/execute_notebooks: force/execute_notebooks: "off"/' -e 's|lagpair_offline: book/_ext|lagpair_offline: $(CURDIR)/book/_ext|' _config.yml > _build/_config_stored.yml
	$(BIN)/jupyter-book build . --config _build/_config_stored.yml -W -n --keep-going
	$(BIN)/python tools/check_offline_html.py _build/html $(if $(CI),--require-browser,)

lab: $(STAMP)
	$(BIN)/jupyter lab book/

execute: $(STAMP)
	for nb in book/*.ipynb; do echo "== $$nb"; $(BIN)/jupyter nbconvert --to notebook --execute --inplace --ExecutePreprocessor.timeout=600 $$nb || exit 1; done

paper: $(STAMP)
	$(BIN)/python -m lagpair reproduce --scale paper --progress

bench: $(STAMP)
	$(BIN)/python -m lagpair bench
	for b in benchmarks/bench_*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean:
	rm -rf _build .pytest_cache
	find lagpair benchmarks -name '*.nbi' -delete -o -name '*.nbc' -delete
