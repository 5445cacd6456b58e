# One command each: `make demo`, `make test`, `make docs`, `make bench`.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
export NUMBA_THREADING_LAYER_PRIORITY ?= omp tbb workqueue

.PHONY: demo test validate docs bench paper clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[test]"
	touch $(STAMP)

$(VENV)/.docs: $(STAMP)
	$(PY) -m pip install --quiet -e ".[test,docs]"
	touch $(VENV)/.docs

demo: $(STAMP)
	$(VENV)/bin/rockimpact impact --scale demo --out results/demo

test: $(STAMP)
	$(PY) -m pytest -q

validate: $(STAMP)
	$(PY) -m pytest -q --validate -m validation || [ $$? -eq 5 ]  # 5: none collected yet

docs: $(VENV)/.docs
	$(VENV)/bin/sphinx-build -q -W -b html docs docs/_build/html

bench: $(STAMP)
	$(PY) benchmarks/dem_throughput.py --json
	$(PY) benchmarks/dem_stability.py --json
	$(PY) benchmarks/bimpam.py --json
	$(PY) benchmarks/strata.py --json

# the paper's campaigns (examples/paper/*.toml) at demo scale, and the tables the docs draw
# (examples/paper/results/<name>/: campaign.csv, ensemble.csv, histories.csv, probes.csv,
# and field.csv where the campaign records the velocity field);
# about 1.5 h here (2026-12-25), the strata of the demo scale cached (Cu = 1.25 and 2, the
# stiffer law and the Hertzian grains of Fig. 15 pluviate 23 of their own; fig15_crushing
# alone takes 44 min)
paper: $(STAMP)
	for f in examples/paper/*.toml; do \
	  n=$$(basename $$f .toml); \
	  $(VENV)/bin/rockimpact campaign $$f --out results/paper/$$n --quiet || exit 1; \
	  mkdir -p examples/paper/results/$$n; \
	  cp results/paper/$$n/campaign.csv results/paper/$$n/ensemble.csv \
	     results/paper/$$n/histories.csv results/paper/$$n/probes.csv \
	     examples/paper/results/$$n/; \
	  if [ -f results/paper/$$n/field.csv ]; then \
	    cp results/paper/$$n/field.csv examples/paper/results/$$n/; fi; \
	done

clean:
	rm -rf $(VENV) docs/_build docs/auto_examples results
