# graindamp: bootstrap a local virtual environment and run the project from it.
#   make venv   create .venv (if missing) and install -e '.[test]' (only when pyproject.toml changed)
#   make run    quickstart case
#   make test   pytest (never runs bench/)
#   make bench  every bench/*.py script, one after another
#   make clean  remove outputs and test caches (keeps .venv; `make distclean` also removes .venv
#               and the settled beds, $GRAINDAMP_CACHE/beds or ~/.cache/graindamp/beds)

PY    ?= python3
VENV  := .venv
VPY   := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.DEFAULT_GOAL := test
.PHONY: venv run test bench clean distclean

venv: $(STAMP)

# The interpreter exists once `python -m venv` has run; it is not rebuilt when
# pyproject.toml changes (order-only), only the install step below is.
$(VPY):
	$(PY) -m venv $(VENV)

$(STAMP): pyproject.toml | $(VPY)
	$(VPY) -m pip install --upgrade pip
	$(VPY) -m pip install -e '.[test]'
	touch $@

run: venv
	$(VENV)/bin/graindamp run cases/quickstart.toml

test: venv
	$(VPY) -m pytest -q

bench: venv
	@set -e; for script in bench/*.py; do \
	  [ -e "$$script" ] || { echo "no bench/*.py scripts"; break; }; \
	  echo "== $$script"; \
	  $(VPY) "$$script"; \
	done

clean:
	rm -rf out/ .pytest_cache/ .hypothesis/ *.egg-info/
	find . -path ./$(VENV) -prune -o -type d -name __pycache__ -prune -exec rm -rf {} +

distclean: clean
	rm -rf $(VENV) .cache/ "$${GRAINDAMP_CACHE:-$$HOME/.cache/graindamp}/beds"
