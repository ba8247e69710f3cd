# The two commands a newcomer needs: `make run` and `make test`.
# Both create the virtual environment in .venv when it is missing.
PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
CORES  ?= 2

.PHONY: run test test-fast dry-run report benchmarks readme-figures real-objects clean-results venv

venv: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[workflow,test]'
	@touch $@

## Reproduce the default study end to end (snakemake --cores 2 on config/config.yaml).
run: venv
	$(BIN)/snakemake --cores $(CORES)

## Everything the tests need, then the whole test suite (unit + workflow end-to-end).
test: venv
	$(BIN)/python -m pytest

## Unit tests only (seconds).
test-fast: venv
	$(BIN)/python -m pytest tests/unit -q

dry-run: venv
	$(BIN)/snakemake -n --cores $(CORES)

report: venv
	$(BIN)/snakemake --cores $(CORES) --report results/report.html

## The README's pictures, copied from a real run of the default study (make run first).
README_FIGURES := grasps_barrett.png grasps_sdh.png execution_barrett.gif label_counts.png \
                  table1_vs_paper.png table2_vs_paper.png metric_distributions.png confusion_matrices.png \
                  failure_modes.png success_rates.png metric_correlation.png metric_success_auc.png
readme-figures: run
	mkdir -p docs/img
	cd results/figures && cp $(README_FIGURES) ../../docs/img/
	$(BIN)/python benchmarks/readme_tables.py

benchmarks: venv
	$(BIN)/python benchmarks/run_all.py

## The three hands on four real models that pybullet ships (config/real_objects.yaml), in runs/real_objects;
## its families and label tables go to benchmarks/results/real_objects_{families,labels}.md (stamped with commit and machine).
real-objects: venv
	$(BIN)/snakemake --cores $(CORES) --configfile config/real_objects.yaml --directory runs/real_objects
	$(BIN)/python benchmarks/stamp_table.py runs/real_objects/results/tables/families.md \
		benchmarks/results/real_objects_families.md "make real-objects (config/real_objects.yaml)"
	$(BIN)/python benchmarks/stamp_table.py runs/real_objects/results/tables/label_sensitivity.md \
		benchmarks/results/real_objects_labels.md "make real-objects (config/real_objects.yaml)"

clean-results:
	rm -rf results/* .snakemake logs
	git checkout results/README.md
