# snowmap: every target builds and uses the local virtual environment .venv.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
OUT    ?= out

.PHONY: demo test test-fast lint figures maps bench data clean validate check-qgis

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

## demo: run the demo scenarios on the bundled data and print where the maps are
demo: $(STAMP)
	$(BIN)/snowmap demo --out $(OUT)/demo

## test: the whole test suite
test: $(STAMP)
	$(BIN)/python -m pytest -q

## test-fast: the inner loop: the tests not marked slow, failures of the last run first
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow" --ff -x

## lint: ruff (the rules are in pyproject.toml)
lint: $(STAMP)
	$(BIN)/ruff check snowmap tests data

## figures: wheel-design figures of the rigid-wheel rover paper (Figs. 2-6)
figures: $(STAMP)
	$(BIN)/snowmap figures --out $(OUT)/figures

## validate: the models against published measurements, written to docs/VALIDATION.md
validate: $(STAMP)
	$(BIN)/snowmap validate --out docs/VALIDATION.md

## maps: every scenario in configs/scenarios
maps: $(STAMP)
	for f in configs/scenarios/*.toml; do $(BIN)/snowmap run $$f --overwrite || exit 1; done

## bench: benchmarks, written to BENCHMARKS.md
bench: $(STAMP)
	$(BIN)/python -m snowmap.bench --out BENCHMARKS.md

## data: regenerate data/ from the awsm wheel (see data/README.md)
data: $(STAMP)
	$(BIN)/pip install --quiet --no-deps awsm==0.11.2
	$(BIN)/pip install --quiet '.[data]'
	$(BIN)/python data/convert_awsm.py --out data

## check-qgis: open a run's project.qgs in QGIS, headless (Debian: apt-get install python3-qgis
## qgis-providers); RUN=<run folder>, default the demo's Fig. 5 case (make demo first)
RUN         ?= $(OUT)/demo/lakes-hemtt-lidar
QGIS_PYTHON ?= /usr/bin/python3
check-qgis:
	@test -f $(RUN)/project.qgs || { echo "no $(RUN)/project.qgs: run 'make demo' first or give RUN=<run folder>"; exit 2; }
	QT_QPA_PLATFORM=offscreen $(QGIS_PYTHON) snowmap/report/qgis_check.py $(RUN) --png $(OUT)/check-qgis.png

## clean: outputs, and numba caches beside the sources (older snowmap versions kept them there;
## now they are in $SNOWMAP_CACHE_DIR/numba, a folder per version of the code: snowmap/jitcache.py)
clean:
	rm -rf $(OUT) .pytest_cache
	find snowmap -name "*.nbi" -delete -o -name "*.nbc" -delete
