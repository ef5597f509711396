# Two commands do all set-up: `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
TSTAMP := $(VENV)/.installed-test

.PHONY: demo test venv clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip

$(STAMP): pyproject.toml | $(PY)
	$(PY) -m pip install -q -e .
	touch $@

$(TSTAMP): pyproject.toml | $(PY)
	$(PY) -m pip install -q -e '.[test,humans]'
	touch $(STAMP) $@

venv: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/equipoise demo --out out/demo

test: $(TSTAMP)
	$(PY) -m pytest -q

clean:
	rm -rf $(VENV) out build src/*.egg-info
