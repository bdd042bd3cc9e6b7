# Two commands for a new user: `make demo` (the main job) and `make test` (the test suite).
# Each creates .venv when it is missing and installs, from requirements.lock (exact versions and
# hashes for CPython 3.11 on Linux x86-64), every dependency of the extras below; the package itself
# goes in editable with --no-deps. `make docs` builds the documentation site into site/, `make lock`
# refreshes the lock, `make test-latest` runs the suite on the newest versions pyproject.toml allows
# (an early warning; CI tests the lock).
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
LOCK   := requirements.lock
EXTRAS := test,robust,compare,fast,logs,cluster,sim,docs,ident,mpc
UV_VERSION := 0.13.15
LATEST := .venv-latest

.PHONY: demo test lint docs bench lock test-latest clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(STAMP): $(BIN)/python $(LOCK) pyproject.toml
	$(BIN)/python -m pip install --quiet --require-hashes --no-deps -r $(LOCK)
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation -e .
	$(BIN)/python -m pip check
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/uavtrack compare --plant all --disturbances --out results/compare

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/mypy

# The documentation site (mkdocs.yml; API pages from the docstrings). --strict: a warning fails the build.
docs: $(STAMP)
	$(BIN)/mkdocs build --strict --site-dir site

# The suite: lint, the docs build, the tests and the doctests of src/uavtrack (pyproject.toml testpaths).
test: lint docs
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	for b in benchmarks/*.py; do $(BIN)/python $$b --quick || exit 1; done

# The lock: every extra above plus the build requirements, for CPython 3.11 on Linux x86-64.
lock: $(BIN)/python
	$(BIN)/python -m pip install --quiet uv==$(UV_VERSION)
	$(BIN)/uv pip compile pyproject.toml requirements-build.in $(foreach e,$(subst $(comma), ,$(EXTRAS)),--extra $(e)) \
		--generate-hashes --python-version 3.11 --python-platform x86_64-manylinux_2_28 \
		--custom-compile-command "make lock" --upgrade -o $(LOCK)

test-latest:
	rm -rf $(LATEST)
	$(PYTHON) -m venv $(LATEST)
	$(LATEST)/bin/python -m pip install --quiet --upgrade pip
	$(LATEST)/bin/python -m pip install --quiet --upgrade -e ".[$(EXTRAS)]"
	$(LATEST)/bin/ruff check src tests benchmarks
	$(LATEST)/bin/mypy
	UAVTRACK_UNLOCKED=1 $(LATEST)/bin/python -m pytest -q -p no:cacheprovider

clean:
	rm -rf $(VENV) $(LATEST) results site .pytest_cache .ruff_cache .mypy_cache

comma := ,
