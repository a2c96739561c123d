# The README's commands. `make test` and `make demo` create .venv on first use.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
TORCH_CPU := torch==2.13.0

.PHONY: install test demo bench lint clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip

# CPU torch only when no torch is importable: a user's own torch is left alone.
$(STAMP): $(PY) setup.cfg pyproject.toml
	$(PY) -c "import torch" 2>/dev/null || $(PY) -m pip install -q $(TORCH_CPU)
	$(PY) -m pip install -q -e ".[test]"
	touch $(STAMP)

install: $(STAMP)

# -n auto: one pytest-xdist worker per core; --dist loadfile keeps a module (and its fixtures) on one worker
test: $(STAMP)
	$(PY) -m pytest -q -n auto --dist loadfile tests

demo: $(STAMP)
	$(PY) -m sb3_dsach demo --out demo_output

bench: $(STAMP)
	$(PY) benchmarks/update_speed.py
	$(PY) benchmarks/env_speed.py
	$(PY) benchmarks/replay_speed.py

lint: $(STAMP)
	$(PY) -m ruff check sb3_dsach tests benchmarks

clean:
	rm -rf $(VENV) build *.egg-info demo_output
