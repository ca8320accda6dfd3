# The quick start: `make demo` and `make test`. Both create .venv on first use.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test bench-parse bench-diff schema expected clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

# The diff exits 1 when walls differ (its gate for acdream's CI); here that is the expected result.
# It also draws the hall as retail and acdream before Fix D put it on screen, in demo.png.
demo: $(STAMP)
	$(BIN)/aclight diff aclight/data/holtburg-meeting-hall.log --render demo.png || [ $$? -eq 1 ]

test: $(STAMP)
	$(BIN)/python -m pytest

bench-parse: $(STAMP)
	$(BIN)/aclight bench parse

bench-diff: $(STAMP)
	$(BIN)/aclight bench diff

schema: $(STAMP)
	$(BIN)/aclight schema

# Rewrites captures/**/*.expected.json from the parser's current output: review the diff.
expected: $(STAMP)
	$(BIN)/python captures/update_expected.py

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .hypothesis
