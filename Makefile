# pipefsi developer commands. `make test` is what CI runs.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: test test-slow verify bench demo venv clean browser readme-screenshot

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[test,plot,dask,report]"
	touch $(STAMP)

venv: $(STAMP)

# the default suite (slow validation and stress cases deselected); CI runs both
test: $(STAMP)
	$(PY) -m pytest -q -m "not slow"

test-slow: $(STAMP)
	$(PY) -m pytest -q -m slow

# the verification and validation catalogue (fast subset; VERIFY=--all for all)
verify: $(STAMP)
	$(VENV)/bin/pipefsi verify $(VERIFY)

# performance benchmarks (on demand; writes docs/performance.md)
bench: $(STAMP)
	$(PY) benchmarks/perf.py

# The main job: the seed's System 1 (assumed geometry) through the command
# line -- modes table to the terminal, results and plots into results/demo/
DEMO := results/demo
demo: $(STAMP)
	mkdir -p $(DEMO)
	$(VENV)/bin/pipefsi modes examples/system1.toml --fmax 300 --overwrite \
	    -o $(DEMO)/modes.csv --plot $(DEMO)/modes.png
	$(VENV)/bin/pipefsi frf examples/system1.toml --excite C2:fx --respond ACC:p \
	    --respond H1:ux --fmin 1 --fmax 300 --points 1500 --overwrite \
	    -o $(DEMO)/frf.nc --plot $(DEMO)/frf.png > /dev/null
	cd examples && ../$(PY) system1.py ../$(DEMO)
	$(VENV)/bin/pipefsi report examples/system1.toml --fmax 300 --excite C2:fx \
	    --respond ACC:p --respond H1:ux --fmin 1 --points 1500 --overwrite -o $(DEMO)/report.html
	@echo "pipefsi demo: results and plots are in $(CURDIR)/$(DEMO)/"
	@echo "pipefsi demo: the HTML report (open it in a browser): $(CURDIR)/$(DEMO)/report.html"

# the system Chromium and its driver, for the report's browser test (Debian
# packages; needs root: without it the test is skipped and says why)
browser:
	@if command -v chromium >/dev/null && command -v chromedriver >/dev/null; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    (apt-get install -y chromium chromium-driver >/dev/null 2>&1 || \
	     (apt-get update >/dev/null 2>&1 && apt-get install -y chromium chromium-driver >/dev/null 2>&1)) \
	    || echo "make browser: apt-get could not install chromium chromium-driver; the browser test will be skipped"; \
	else echo "make browser: not root (or no apt-get): cannot install chromium chromium-driver; the browser test will be skipped"; fi

# the README's screenshot of the report, taken by the browser test itself
readme-screenshot: $(STAMP) browser
	PIPEFSI_README_SCREENSHOT=docs/img/report_modes.png $(PY) -m pytest -q \
	    tests/test_report_html.py -k chromium

clean:
	rm -rf $(VENV) build src/*.egg-info .pytest_cache
