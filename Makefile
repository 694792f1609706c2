# Two entry points: `make run` (the XB60 pipeline) and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT := exports/xb60

.PHONY: run test install system clean

# Debian packages the tests use: FreeCAD validates the STEP files, Chromium loads
# the report, CalculiX solves the FEM decks. Installed as root when missing.
SYSTEM_COMMANDS := freecadcmd chromium chromedriver ccx
SYSTEM_PACKAGES := freecad chromium chromium-driver calculix-ccx
system:
	@missing=0; for c in $(SYSTEM_COMMANDS); do command -v $$c >/dev/null 2>&1 || missing=1; done; \
	if [ $$missing = 1 ]; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends $(SYSTEM_PACKAGES); \
	  else echo "some of $(SYSTEM_COMMANDS) missing and cannot be installed here: their tests will be skipped"; fi; fi

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	echo '*' > $(VENV)/.gitignore
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[cad,test]'
	touch $(STAMP)

install: $(STAMP)

run: $(STAMP) system
	mkdir -p $(OUT)
	$(BIN)/hdcad analyze templates/xb60-initial.toml --plot $(OUT)/initial.png > $(OUT)/initial.txt
	$(BIN)/hdcad analyze templates/xb60-seed-optimum.toml --plot $(OUT)/seed-optimum.png > $(OUT)/seed-optimum.txt
	$(BIN)/hdcad optimize templates/xb60-initial.toml -o $(OUT)/optimum.toml --json > $(OUT)/optimum.json
	$(BIN)/hdcad analyze $(OUT)/optimum.toml --plot $(OUT)/optimum.png > $(OUT)/optimum.txt
	$(BIN)/hdcad optimize templates/xb60-initial.toml --cases --pareto $(OUT)/pareto.png --results $(OUT)/cases.json \
		> $(OUT)/cases.txt
	$(BIN)/hdcad optimize templates/xb60-initial.toml --cases --no-root-constraints \
		--pareto $(OUT)/pareto-seed-constraints.png > $(OUT)/cases-seed-constraints.txt
	$(BIN)/hdcad build $(OUT)/optimum.toml -o $(OUT) --format step,stl,dxf > $(OUT)/build.txt
	$(BIN)/hdcad check $(OUT)/optimum.toml --plot $(OUT)/check.png > $(OUT)/check.txt
	$(BIN)/hdcad fem $(OUT)/optimum.toml -o $(OUT)/fem --convergence --compare templates/xb60-initial.toml \
		> $(OUT)/fem.txt
	$(BIN)/hdcad fem $(OUT)/optimum.toml --torque 40 --mesh-size 0.2 -o $(OUT)/fem-torque --convergence \
		--compare templates/xb60-initial.toml > $(OUT)/fem-torque.txt
	$(BIN)/hdcad fem $(OUT)/optimum.toml --cup -o $(OUT)/fem-cup --convergence --compare templates/xb60-initial.toml \
		> $(OUT)/fem-cup.txt
	cat $(OUT)/initial.txt $(OUT)/seed-optimum.txt $(OUT)/optimum.txt $(OUT)/cases.txt $(OUT)/cases-seed-constraints.txt \
		$(OUT)/build.txt $(OUT)/check.txt $(OUT)/fem.txt $(OUT)/fem-torque.txt $(OUT)/fem-cup.txt
	$(BIN)/hdcad report $(OUT)/optimum.toml --compare templates/xb60-initial.toml --optimization $(OUT)/cases.json \
		--fem $(OUT)/fem/summary.json --fem $(OUT)/fem-torque/summary.json --fem $(OUT)/fem-cup/summary.json \
		-o $(OUT)/report.html
	@echo "results in $(OUT)/; design review: $(OUT)/report.html"

test: $(STAMP) system
	$(BIN)/python -m pytest -q

clean:
	rm -rf $(VENV)
