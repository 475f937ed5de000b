# Entry points: `make demo` (the default example) and `make test` (every test).
# Both create .venv/ with pinned packages and build the extension in release mode.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.deps-installed
OUT ?= results

.PHONY: demo test build verify docs clean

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

verify: build
	$(VENV)/bin/exdem verify

docs: build
	$(PY) docs/make_figures.py

clean:
	rm -rf $(VENV) target $(OUT) python/exdem/_core*.so
