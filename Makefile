# The two commands of the README: `make demo` runs the main job, `make test` runs the tests.
# Both create .venv with python3 and install Ariadne into it on first use.

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp
OUT ?= out

.PHONY: demo exports test bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

# The main job: the default simulation (a working day of three robots in robobench).
demo: $(STAMP)
	$(BIN)/ariadne simulate --out runs/demo

# The shipped building's checks and exports (what `make demo` did before the simulator).
exports: $(STAMP)
	$(BIN)/ariadne building check buildings/robobench
	$(BIN)/ariadne building show buildings/robobench
	@for fmt in gnuplot svg png vrml; do \
		$(BIN)/ariadne building export buildings/robobench --format $$fmt -o $(OUT)/robobench/$$fmt || exit $$?; \
	done
	@echo "exports written to $(OUT)/robobench/"

test: $(STAMP)
	bash scripts/install-system-deps
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	@for name in $$($(BIN)/ariadne bench | cut -f1); do $(BIN)/ariadne bench $$name || exit $$?; done

clean:
	rm -rf $(VENV) $(OUT) runs .pytest_cache .ruff_cache .hypothesis
