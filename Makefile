# Every target is self-contained on a fresh machine: it creates .venv and installs the
# project (with the extras it needs) before running.
PY      ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
STAMP   := $(VENV)/.installed
PORT    ?= 8000
LINTED  := solver server gh_client tests bench docs
TYPED   := solver server

.PHONY: test serve lint bench venv cholmod web chromium clean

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

# The web page's front-end libraries (three.js from the npm registry, web/package-lock.json)
# into web/node_modules, which server/routers/page.py serves at /web/vendor/. npm ci runs
# when node_modules is missing or older than the lock file; its output goes to
# web/npm-ci.log, shown only when it fails. Without npm the page at / says to run make web.
WEB_STAMP := web/node_modules/.package-lock.json
WEB_LOG   := web/npm-ci.log

web: $(WEB_STAMP)

$(WEB_STAMP): web/package.json web/package-lock.json
	@if ! command -v npm >/dev/null; then \
		echo "web: npm not found; install Node.js and npm, then run make web (until then / says so)"; exit 0; fi; \
	echo "web: installing the page's front-end libraries (npm ci in web/)"; \
	(cd web && npm ci --no-audit --no-fund --loglevel=error) >$(WEB_LOG) 2>&1 \
		|| { cat $(WEB_LOG); echo "error: npm ci in web/ failed (log: $(WEB_LOG))"; exit 1; }; \
	touch $(WEB_STAMP)

# Debian's Chromium for the browser tests (tests/browser: Playwright drives it; no browser
# download). Best effort, as root with apt; without it those tests skip. NO_CHROMIUM=1 skips.
chromium:
	@if [ -n "$$NO_CHROMIUM" ]; then echo "chromium: skipped (NO_CHROMIUM set)"; exit 0; fi; \
	if [ -x /usr/bin/chromium ]; then exit 0; fi; \
	if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
		echo "chromium: installing Debian's chromium (apt, for the browser tests)"; \
		(apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium) >/dev/null 2>&1 || true; \
	fi; \
	if [ -x /usr/bin/chromium ]; then echo "chromium: available"; \
	else echo "chromium: not available; the browser tests (tests/browser) will skip"; fi

# Static checks first (ruff, then mypy); any finding fails the target.
test: $(STAMP) web chromium
	$(VPY) -m ruff check $(LINTED)
	$(VPY) -m mypy $(TYPED)
	$(VPY) -m pytest -q

serve: $(STAMP) web
	$(VPY) -m server --port $(PORT)

lint: $(STAMP)
	$(VPY) -m ruff check $(LINTED)
	$(VPY) -m mypy $(TYPED)

bench: $(STAMP)
	$(VPY) bench/solver_scaling.py --quick
	$(VPY) bench/simulate.py --quick
	$(VPY) bench/initial_guess.py
	$(VPY) bench/fit.py --quick
	$(VPY) bench/interactive.py --no-hops
	$(VPY) bench/vs_libshell.py --sizes 441,1681
	$(VPY) bench/slender.py --presets preview

clean:
	rm -rf $(VENV) .pytest_cache
