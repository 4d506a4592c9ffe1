# lmesim developer entry points. Everything runs inside .venv, created on demand.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= runs/default

.PHONY: run test lint validate bench clean clean-cache

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev,sweep]'
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/lmesim run examples/rfw_p265gh.toml --out $(OUT)

test: $(STAMP)
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/python -m pytest

validate: $(STAMP)
	$(BIN)/python -m lmesim.app.validate --out runs/validate --report docs/validation.md

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_basis.py
	$(BIN)/python benchmarks/bench_assembly.py
	$(BIN)/python benchmarks/bench_corrections.py
	$(BIN)/python benchmarks/bench_solvers.py
	NUMBA_NUM_THREADS=1 $(BIN)/python benchmarks/bench_materials.py
	$(BIN)/python benchmarks/bench_materials.py
	$(BIN)/python benchmarks/bench_small_run.py
	$(BIN)/python benchmarks/bench_scaling.py

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks

clean:
	rm -rf $(VENV) runs .pytest_cache
	find src -name '*.nbi' -delete -o -name '*.nbc' -delete

# numba caches each kernel by its own file's time stamp: after editing a module that other
# kernels call (e.g. materials/flow_stress.py), drop the caches so the callers recompile
clean-cache:
	find src -name '*.nbi' -delete -o -name '*.nbc' -delete
