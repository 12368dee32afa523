# `make demo` and `make test` set everything up on a fresh machine (they create .venv).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.mjland-installed
# torch first and pinned: torchrl 0.14.1's compiled parts need torch 2.14.
TORCH := torch==2.14.1

.PHONY: demo test lint docs bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check $(TORCH)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/mjland eval ship_landing/vertical --policy pid --episodes 20 --seed 7 \
		--out renders/demo/ship_landing_vertical_pid.json
	$(BIN)/mjland eval ship_landing/vertical --policy pretrained --episodes 20 --seed 7 \
		--out renders/demo/ship_landing_vertical_pretrained.json
	$(BIN)/mjland render ship_landing/vertical --policy pretrained --seed 7 \
		--task-kwarg sea_state=5 --out renders/ship_landing_vertical_pretrained.mp4 \
		--still renders/ship_landing_vertical_pretrained.png
	$(BIN)/mjland render ship_landing/vertical --policy pid --seed 7 \
		--task-kwarg sea_state=5 --depth --out renders/ship_landing_vertical.mp4 \
		--still renders/ship_landing_vertical.png
	$(BIN)/mjland render ship_landing/full --policy pid --seed 7 \
		--task-kwarg sea_state=5 --depth --out renders/ship_landing_full.mp4
	$(BIN)/mjland render rocket/gimbal --policy scripted --seed 7 \
		--out renders/rocket_gimbal.mp4 --still renders/rocket_gimbal.png
	$(BIN)/mjland render intercept/depth --policy scripted --seed 7 --depth \
		--out renders/intercept_depth.mp4 --still renders/intercept_depth.png

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

# Two processes (pytest-xdist), one per core; each test file runs whole in one of them, so a
# file's module-scoped set-ups (a Ray cluster, trained runs, GL contexts) are made once.
test: lint
	$(BIN)/python -m pytest -q -n 2 --dist loadfile

# The documentation site, into site/; warnings (broken links and references) are errors.
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --quiet --site-dir site

bench: $(STAMP)
	$(BIN)/python benchmarks/env_speed.py
	$(BIN)/python benchmarks/memory.py
	$(BIN)/python benchmarks/render_speed.py
	$(BIN)/python benchmarks/train_speed.py
	$(BIN)/python benchmarks/update_speed.py
	$(BIN)/python benchmarks/export_latency.py
	$(BIN)/python benchmarks/soak.py

clean:
	rm -rf $(VENV) build dist site *.egg-info .pytest_cache .ruff_cache
