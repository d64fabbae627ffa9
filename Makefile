# Every target is self-contained on a fresh machine: it creates .venv and installs the
# project (with the extras it needs) before running.
PY      ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
STAMP   := $(VENV)/.installed
PORT    ?= 8000
LINTED  := solver server gh_client tests bench docs
TYPED   := solver server

.PHONY: test serve lint bench venv cholmod clean

# pip's output (setuptools' warnings about the editable build, ~60 lines) goes to
# $(VENV)/install.log and is shown only when the install fails.
INSTALL_LOG := $(VENV)/install.log

$(VPY):
	@echo "creating $(VENV) with $(PY)"
	@$(PY) -m venv $(VENV)
	@$(VPY) -m pip install --quiet --upgrade pip >$(INSTALL_LOG) 2>&1 \
		|| { cat $(INSTALL_LOG); echo "error: upgrading pip in $(VENV) failed (log: $(INSTALL_LOG))"; exit 1; }

$(STAMP): $(VPY) pyproject.toml
	@echo "installing the project into $(VENV) (first run: about a minute)"
	@$(VPY) -m pip install --quiet -e ".[dev,server]" >$(INSTALL_LOG) 2>&1 \
		|| { cat $(INSTALL_LOG); echo "error: installing the project into $(VENV) failed (log: $(INSTALL_LOG))"; exit 1; }
	@$(MAKE) --no-print-directory cholmod
	@touch $(STAMP)

venv: $(STAMP)

# Optional accelerator: CHOLMOD (scikit-sparse < 0.5, built against the system's
# SuiteSparse). Best effort: when it cannot be had, the solver uses SciPy's SuperLU,
# which is tested too. Set NO_CHOLMOD=1 to skip.
cholmod: $(VPY)
	@if [ -n "$$NO_CHOLMOD" ]; then echo "cholmod: skipped (NO_CHOLMOD set)"; exit 0; fi; \
	if $(VPY) -c "import sksparse.cholmod" 2>/dev/null; then exit 0; fi; \
	if [ ! -f /usr/include/suitesparse/cholmod.h ] && [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
		echo "cholmod: installing libsuitesparse-dev (apt)"; \
		(apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libsuitesparse-dev libopenblas-dev) >/dev/null 2>&1 || true; \
	fi; \
	if [ -f /usr/include/suitesparse/cholmod.h ]; then \
		$(VPY) -m pip install --quiet "scikit-sparse>=0.4.12,<0.5" >/dev/null 2>&1 || true; \
	fi; \
	if $(VPY) -c "import sksparse.cholmod" 2>/dev/null; then echo "cholmod: available"; \
	else echo "cholmod: not available; using SciPy SuperLU"; fi

# Static checks first (ruff, then mypy); any finding fails the target.
test: $(STAMP)
	$(VPY) -m ruff check $(LINTED)
	$(VPY) -m mypy $(TYPED)
	$(VPY) -m pytest -q

serve: $(STAMP)
	$(VPY) -m server --port $(PORT)

lint: $(STAMP)
	$(VPY) -m ruff check $(LINTED)
	$(VPY) -m mypy $(TYPED)

bench: $(STAMP)
	$(VPY) bench/solver_scaling.py --quick
	$(VPY) bench/simulate.py --quick
	$(VPY) bench/initial_guess.py

clean:
	rm -rf $(VENV) .pytest_cache
