# Two commands do all set-up: `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
TSTAMP := $(VENV)/.installed-test

.PHONY: demo test docs venv clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip

$(STAMP): pyproject.toml | $(PY)
	$(PY) -m pip install -q -e .
	touch $@

$(TSTAMP): pyproject.toml | $(PY)
	$(PY) -m pip install -q -e '.[test,docs,humans,opensim]'
	touch $(STAMP) $@

venv: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/equipoise demo --out out/demo

test: $(TSTAMP)
	$(PY) -m pytest -q

# the documentation site (guides and API reference) into build/site, warnings as errors
docs: $(TSTAMP)
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs build --strict -d build/site

clean:
	rm -rf $(VENV) out build src/*.egg-info
