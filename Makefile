# Two entry points: `make run` (the XB60 pipeline) and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT := exports/xb60

.PHONY: run test install system clean

# FreeCAD validates the STEP files in the tests; installed from Debian's packages as root.
system:
	@command -v freecadcmd >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends freecad; \
	  else echo "freecadcmd missing and cannot be installed here: the FreeCAD test will be skipped"; fi; }

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	echo '*' > $(VENV)/.gitignore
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
	$(BIN)/hdcad build $(OUT)/optimum.toml -o $(OUT) --format step,stl,dxf > $(OUT)/build.txt
	$(BIN)/hdcad check $(OUT)/optimum.toml --plot $(OUT)/check.png > $(OUT)/check.txt
	cat $(OUT)/initial.txt $(OUT)/seed-optimum.txt $(OUT)/optimum.txt $(OUT)/cases.txt $(OUT)/cases-seed-constraints.txt \
		$(OUT)/build.txt $(OUT)/check.txt
	@echo "results in $(OUT)/"

test: $(STAMP) system
	$(BIN)/python -m pytest -q

clean:
	rm -rf $(VENV)
