# Three entry points: `make run` (the XB60 pipeline), `make test`, and `make validate`
# (the convergence studies, the seed's comparisons and the seed's constraints).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT := exports/xb60
HD := $(BIN)/hdcad
INITIAL := templates/xb60-initial.toml

.PHONY: run test validate install system clean

# Debian packages the tests use: FreeCAD validates the STEP files, Chromium loads
# the report, CalculiX solves the FEM decks, Xvfb gives FreeCAD's GUI a display for the
# workbench test. Installed as root when missing.
SYSTEM_COMMANDS := freecadcmd chromium chromedriver ccx xvfb-run
SYSTEM_PACKAGES := freecad chromium chromium-driver calculix-ccx xvfb xauth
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

# The XB60 drive: the seed's designs analysed, the face optimum (and the design section's, judged over
# the face), the weight cases, its tolerance analysis and the robust optimum, the solids, the mesh
# check, one solve of each FE model at its default mesh, the wind-up curve on a coarse mesh, the datasheets (the
# optimum, the optimum that keeps every section's ratcheting torque above the one where the optimum
# is weakest (its inner end), the seed's two designs), the report and summary.md. The wind-up, the one long
# step, runs beside the steps that do not need it: CalculiX keeps the two cores busy only part of the time.
STRENGTH := --min-ratcheting-torque 1375
run: $(STAMP) system
	mkdir -p $(OUT)
	$(HD) analyze $(INITIAL) --plot $(OUT)/initial.png > $(OUT)/initial.txt
	$(HD) analyze templates/xb60-seed-optimum.toml --plot $(OUT)/seed-optimum.png > $(OUT)/seed-optimum.txt
	$(HD) optimize $(INITIAL) -o $(OUT)/optimum.toml > $(OUT)/optimize.txt
	$(HD) optimize $(INITIAL) --objective section -o $(OUT)/planar.toml > $(OUT)/planar.txt
	$(HD) analyze $(OUT)/optimum.toml --plot $(OUT)/optimum.png > $(OUT)/optimum.txt
	$(HD) analyze $(OUT)/planar.toml > $(OUT)/planar-face.txt
	$(HD) stiffness $(OUT)/optimum.toml --mesh-size 0.4 -o $(OUT)/stiffness --plot $(OUT)/stiffness.png \
		> $(OUT)/stiffness.txt & stiffness=$$!; \
	$(HD) optimize $(INITIAL) --cases --pareto $(OUT)/pareto.png --results $(OUT)/cases.json > $(OUT)/cases.txt && \
	$(HD) tolerance $(OUT)/optimum.toml --plot $(OUT)/tolerance.png > $(OUT)/tolerance.txt && \
	$(HD) optimize $(INITIAL) --robust -o $(OUT)/robust.toml > $(OUT)/robust.txt && \
	$(HD) tolerance $(OUT)/robust.toml --plot $(OUT)/tolerance-robust.png > $(OUT)/tolerance-robust.txt && \
	$(HD) build $(OUT)/optimum.toml -o $(OUT) --format step,stl,dxf > $(OUT)/build.txt && \
	$(HD) check $(OUT)/optimum.toml --plot $(OUT)/check.png > $(OUT)/check.txt && \
	$(HD) fem $(OUT)/optimum.toml -o $(OUT)/fem > $(OUT)/fem.txt && \
	$(HD) fem $(OUT)/optimum.toml --torque 40 -o $(OUT)/fem-torque > $(OUT)/fem-torque.txt && \
	$(HD) fem $(OUT)/optimum.toml --cup -o $(OUT)/fem-cup > $(OUT)/fem-cup.txt && \
	$(HD) optimize $(INITIAL) $(STRENGTH) -o $(OUT)/strength.toml > $(OUT)/strength.txt && \
	$(HD) datasheet $(OUT)/strength.toml -o $(OUT)/datasheet-strength > $(OUT)/datasheet-strength.txt && \
	$(HD) datasheet $(INITIAL) --no-fe -o $(OUT)/datasheet-initial > $(OUT)/datasheet-initial.txt && \
	$(HD) datasheet templates/xb60-seed-optimum.toml --no-fe -o $(OUT)/datasheet-seed-optimum \
		> $(OUT)/datasheet-seed-optimum.txt; \
	others=$$?; wait $$stiffness && test $$others = 0
	$(HD) datasheet $(OUT)/optimum.toml --stiffness $(OUT)/stiffness/summary.json -o $(OUT)/datasheet > $(OUT)/datasheet.txt
	cat $(OUT)/optimize.txt $(OUT)/cases.txt $(OUT)/tolerance.txt $(OUT)/robust.txt $(OUT)/build.txt $(OUT)/check.txt $(OUT)/fem.txt $(OUT)/fem-torque.txt \
		$(OUT)/fem-cup.txt $(OUT)/stiffness.txt $(OUT)/datasheet.txt $(OUT)/strength.txt $(OUT)/datasheet-strength.txt \
		$(OUT)/datasheet-initial.txt $(OUT)/datasheet-seed-optimum.txt
	$(HD) report $(OUT)/optimum.toml --compare $(INITIAL) --optimization $(OUT)/cases.json \
		--fem $(OUT)/fem/summary.json --fem $(OUT)/fem-torque/summary.json --fem $(OUT)/fem-cup/summary.json \
		--robust $(OUT)/robust.toml --planar $(OUT)/planar.toml --stiffness $(OUT)/stiffness/summary.json \
		--datasheet $(OUT)/datasheet/datasheet.json --datasheet $(OUT)/datasheet-strength/datasheet.json \
		--datasheet $(OUT)/datasheet-initial/datasheet.json --datasheet $(OUT)/datasheet-seed-optimum/datasheet.json \
		-o $(OUT)/report.html --summary $(OUT)/summary.md
	@echo "results in $(OUT)/: summary.md, and the design review report.html"

# The tests marked slow (long studies beside a faster test of the same feature) run in `make validate`. The
# modules run on the machine's two cores, a module to a worker, the longest first (tests/conftest.py); the
# slowest twenty tests are listed at the end: where the half hour goes.
test: $(STAMP) system
	$(BIN)/python -m pytest -q -m "not slow" -n 2 --dist loadfile --durations=20

# Longer studies on the optimum of `make run` (made first if missing), into exports/xb60/validate/, and the
# tests marked slow.
VAL := $(OUT)/validate
validate: $(STAMP) system
	test -f $(OUT)/optimum.toml || $(MAKE) run
	mkdir -p $(VAL)
	$(HD) optimize $(INITIAL) --cases --no-root-constraints --pareto $(VAL)/pareto-seed-constraints.png \
		> $(VAL)/cases-seed-constraints.txt
	$(HD) fem $(OUT)/optimum.toml -o $(VAL)/fem --convergence --compare $(INITIAL) > $(VAL)/fem.txt
	$(HD) fem $(OUT)/optimum.toml --torque 40 -o $(VAL)/fem-torque --convergence --compare $(INITIAL) \
		> $(VAL)/fem-torque.txt
	$(HD) fem $(OUT)/optimum.toml --cup -o $(VAL)/fem-cup --convergence --compare $(INITIAL) > $(VAL)/fem-cup.txt
	$(HD) fem $(OUT)/optimum.toml --cup --free-cylinder -o $(VAL)/fem-cylinder > $(VAL)/fem-cylinder.txt
	$(HD) stiffness $(OUT)/optimum.toml --compare $(OUT)/planar.toml -o $(VAL)/stiffness --plot $(VAL)/stiffness.png \
		> $(VAL)/stiffness.txt
	for h in 0.4 0.3 0.2; do $(HD) stiffness $(OUT)/optimum.toml --levels 2 --no-split --mesh-size $$h \
		-o $(VAL)/stiffness-h$$h --json; done > $(VAL)/stiffness-convergence.jsonl
	$(HD) datasheet $(OUT)/optimum.toml --fe-ratcheting -o $(VAL)/datasheet-fe-ratcheting > $(VAL)/datasheet-fe-ratcheting.txt
	cat $(VAL)/cases-seed-constraints.txt $(VAL)/fem.txt $(VAL)/fem-torque.txt $(VAL)/fem-cup.txt $(VAL)/fem-cylinder.txt \
		$(VAL)/stiffness.txt $(VAL)/stiffness-convergence.jsonl $(VAL)/datasheet-fe-ratcheting.txt
	$(BIN)/python -m pytest -q -m slow
	@echo "validation results in $(VAL)/"

clean:
	rm -rf $(VENV)
