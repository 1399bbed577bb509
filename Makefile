# graindamp: bootstrap a local virtual environment and run the project from it.
#   make venv   create .venv (if missing) and install requirements.lock, then -e . (only when
#               pyproject.toml or requirements.lock changed); uv installs them, pip if uv cannot
#   make lock   re-resolve requirements.lock from pyproject.toml (after changing a dependency)
#   make run    quickstart case
#   make test   pytest (never runs bench/)
#   make bench  every bench/*.py script, one after another (not bench/_*.py, which they import)
#   make clean  remove outputs and test caches (keeps .venv; `make distclean` also removes .venv
#               and the settled beds, $GRAINDAMP_CACHE/beds or ~/.cache/graindamp/beds)

PY    ?= python3
VENV  := .venv
VPY   := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.DEFAULT_GOAL := test
.PHONY: venv lock run test bench clean distclean

venv: $(STAMP)

# The interpreter exists once `python -m venv` has run; it is not rebuilt when
# pyproject.toml changes (order-only), only the install step below is.
$(VPY):
	$(PY) -m venv $(VENV)

# requirements.lock pins every package, direct or not, to what pip resolved from pyproject.toml's
# pins (uv pip compile --universal: one file for Python 3.11 and 3.12): a cold install is the
# same set on every machine. uv installs it 8x faster than pip on this machine (docs in README).
UV_VERSION := 0.13.15
UV         := $(VENV)/bin/uv

$(STAMP): pyproject.toml requirements.lock | $(VPY)
	$(VPY) -m pip install -q uv==$(UV_VERSION) \
	  && $(UV) pip install --python $(VPY) -r requirements.lock \
	  && $(UV) pip install --python $(VPY) --no-deps -e . \
	  || { $(VPY) -m pip install -r requirements.lock && $(VPY) -m pip install --no-deps -e .; }
	touch $@

lock: | $(VPY)
	$(VPY) -m pip install -q uv==$(UV_VERSION)
	$(UV) pip compile pyproject.toml --extra test --universal --python-version 3.11 -o requirements.lock

run: venv
	$(VENV)/bin/graindamp run cases/quickstart.toml

test: venv
	$(VPY) -m pytest -q

bench: venv
	@set -e; for script in bench/*.py; do \
	  [ -e "$$script" ] || { echo "no bench/*.py scripts"; break; }; \
	  case "$$script" in bench/_*) continue;; esac; \
	  echo "== $$script"; \
	  $(VPY) "$$script"; \
	done

clean:
	rm -rf out/ .pytest_cache/ .hypothesis/ *.egg-info/
	find . -path ./$(VENV) -prune -o -type d -name __pycache__ -prune -exec rm -rf {} +

distclean: clean
	rm -rf $(VENV) .cache/ "$${GRAINDAMP_CACHE:-$$HOME/.cache/graindamp}/beds"
