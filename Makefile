# Two entry points: `make run` (the XB60 pipeline) and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT := exports/xb60

.PHONY: run test install clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[cad,test]'
	touch $(STAMP)

install: $(STAMP)

run: $(STAMP)
	mkdir -p $(OUT)
	$(BIN)/hdcad analyze templates/xb60-initial.toml --plot $(OUT)/initial.png > $(OUT)/initial.txt
	$(BIN)/hdcad analyze templates/xb60-seed-optimum.toml --plot $(OUT)/seed-optimum.png > $(OUT)/seed-optimum.txt
	$(BIN)/hdcad optimize templates/xb60-initial.toml -o $(OUT)/optimum.toml --json > $(OUT)/optimum.json
	$(BIN)/hdcad analyze $(OUT)/optimum.toml --plot $(OUT)/optimum.png > $(OUT)/optimum.txt
	$(BIN)/hdcad optimize templates/xb60-initial.toml --cases --pareto $(OUT)/pareto.png > $(OUT)/cases.txt
	$(BIN)/hdcad optimize templates/xb60-initial.toml --cases --no-root-constraints \
		--pareto $(OUT)/pareto-seed-constraints.png > $(OUT)/cases-seed-constraints.txt
	cat $(OUT)/initial.txt $(OUT)/seed-optimum.txt $(OUT)/optimum.txt $(OUT)/cases.txt $(OUT)/cases-seed-constraints.txt
	@echo "results in $(OUT)/"

test: $(STAMP)
	$(BIN)/python -m pytest -q

clean:
	rm -rf $(VENV)
