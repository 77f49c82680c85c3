# grainflow front door. `make demo` and `make test` each set everything up first:
# a virtual environment in .venv, grainflow built in release mode with its dependencies.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.grainflow-installed
SOURCES := $(shell find crates python -name '*.rs' -o -name '*.py' -o -name 'Cargo.toml') pyproject.toml Cargo.toml

.PHONY: setup demo test test-rust test-python bench lint clean

setup: $(STAMP)

$(STAMP): $(SOURCES)
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet ".[test]"
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/grainflow run examples/settle.toml --out out/settle

test: $(STAMP) test-rust test-python

test-rust:
	cargo test --release -p grainflow-core

test-python: $(STAMP)
	cd tests && ../$(PY) -m pytest -q -p no:cacheprovider

# options for run_bench.py, e.g. make bench BENCH_ARGS="--repeat 3" (see bench/README.md)
BENCH_ARGS ?=

bench: $(STAMP)
	$(PY) bench/run_bench.py $(BENCH_ARGS)

LINT_TOOLS := $(VENV)/.lint-tools

$(LINT_TOOLS): $(STAMP)
	$(PY) -m pip install --quiet "ruff>=0.4" "mypy>=1.8"
	touch $(LINT_TOOLS)

lint: $(LINT_TOOLS)
	cargo fmt --all -- --check
	cargo clippy --workspace --all-targets -- -D warnings
	RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --workspace --quiet
	$(VENV)/bin/ruff check python tests bench
	$(VENV)/bin/ruff format --check python tests bench
	$(VENV)/bin/mypy

clean:
	rm -rf $(VENV) target out
