# Entry points: `make demo` (the default example) and `make test` (every test).
# Both create .venv/ with pinned packages and build the extension in release mode.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.deps-installed
OUT ?= results

.PHONY: demo test build verify docs clean fuzz

$(STAMP): requirements-dev.txt
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r requirements-dev.txt
	touch $(STAMP)

build: $(STAMP)
	VIRTUAL_ENV=$(abspath $(VENV)) $(VENV)/bin/maturin develop --release --quiet

demo: build
	$(PY) examples/site_response/run.py --out $(OUT)/site_response

test: build
	cargo test --release --workspace --exclude exdem-py
	# Two test processes on the two cores, each engine single-threaded (the parallel paths are
	# exercised by cargo test and by the thread-count tests, which set their own threads).
	RAYON_NUM_THREADS=1 $(PY) -m pytest -q -n 2 tests

# A longer fuzzing campaign than `make test` runs (issue 13): FUZZ_COUNT mutations of each example
# case file through `exdem check` (files and outcomes kept in $(OUT)/fuzz), then FUZZ_EXAMPLES new
# Hypothesis case dicts through exdem.check and as many record files with motion specs, then the
# Rust property tests scaled alike. About an
# hour on this 2-core machine at the defaults; a failure is listed with the mutation or the shrunk
# example that reproduces it (add it to the tests as a regression case).
FUZZ_COUNT ?= 1000
FUZZ_EXAMPLES ?= 20000
fuzz: build
	RAYON_NUM_THREADS=1 $(PY) tests/test_robustness.py $(OUT)/fuzz $(FUZZ_COUNT)
	RAYON_NUM_THREADS=1 EXDEM_FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) $(PY) -m pytest -q tests/test_robustness.py -k "any_case_dict or any_record_file"
	# The Rust property tests of the case parser, FUZZ_EXAMPLES / 200 times their cargo-test count.
	EXDEM_FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) cargo test --release -p exdem-core fuzz_tests

verify: build
	$(VENV)/bin/exdem verify

docs: build
	$(PY) docs/make_figures.py

clean:
	rm -rf $(VENV) target $(OUT) python/exdem/_core*.so
