# The README's two commands are `make run` and `make test`; both set up what they need.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
NPM_STAMP := frontend/node_modules/.installed
HOST ?= 127.0.0.1
PORT ?= 8000

.PHONY: run test lint bench messages setup frontend frontend-test browsers api-types api-types-check clean

setup: $(STAMP)

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	@touch $(STAMP)

$(NPM_STAMP): frontend/package.json frontend/package-lock.json
	cd frontend && npm ci --no-audit --no-fund
	@touch $(NPM_STAMP)

frontend: $(NPM_STAMP)
	cd frontend && npm run build

frontend-test: $(NPM_STAMP)
	cd frontend && npm test

# The dashboard's API types (frontend/src/api/schema.d.ts), generated from the OpenAPI document.
api-types: $(STAMP) $(NPM_STAMP)
	bash scripts/api-types.sh

# Fails when the committed API types differ from what the running schema generates.
api-types-check: $(STAMP) $(NPM_STAMP)
	@tmp=$$(mktemp -d) && trap 'rm -rf "$$tmp"' EXIT && \
	bash scripts/api-types.sh "$$tmp/schema.d.ts" && \
	{ diff -u frontend/src/api/schema.d.ts "$$tmp/schema.d.ts" || \
	{ echo "frontend/src/api/schema.d.ts is stale: run make api-types" >&2; exit 1; }; }

# Debian's Chromium for the browser tests and pdftoppm for the report test (installed when missing; needs root).
browsers:
	bash scripts/ensure-chromium.sh

run: $(STAMP) frontend
	$(BIN)/shocklab db upgrade
	$(BIN)/shocklab seed-demo
	$(BIN)/shocklab serve --host $(HOST) --port $(PORT)

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/lint-imports

test: lint api-types-check frontend-test browsers
	$(BIN)/python -m pytest -n 2 --dist loadgroup -q

# The translation catalogues (backend/i18n/locale): extract the marked strings, merge them into
# the German and Polish .po files (new ones untranslated, a test fails on those), compile .mo.
LOCALE := backend/i18n/locale
MESSAGE_KEYWORDS := --no-default-keywords -k N_ -k Msg -k gettext:2 -k ngettext:2,3 \
	--project ShockLab --version 0.1.0 --copyright-holder 'the ShockLab developers'
messages: $(STAMP)
	$(BIN)/pybabel extract -F babel.cfg $(MESSAGE_KEYWORDS) --no-location --sort-output \
		--ignore-dirs '.* ._ reports' -o $(LOCALE)/shocklab.pot backend
	$(BIN)/pybabel extract -F babel.cfg $(MESSAGE_KEYWORDS) --no-location --sort-output \
		-o $(LOCALE)/report.pot backend/reports
	for domain in shocklab report; do for lang in de pl; do \
		if [ -f $(LOCALE)/$$lang/LC_MESSAGES/$$domain.po ]; then \
			$(BIN)/pybabel update -D $$domain -l $$lang -i $(LOCALE)/$$domain.pot -d $(LOCALE) \
				--no-fuzzy-matching --ignore-obsolete --no-wrap; \
		else $(BIN)/pybabel init -D $$domain -l $$lang -i $(LOCALE)/$$domain.pot -d $(LOCALE) \
				--no-wrap; fi; \
	done; done
	@# Dates the tools stamp would make every run a change (and a merge conflict); the
	@# compiler stamps today's date into the .mo where the .po has none, so it gets a fixed one.
	sed -i '/^"PO-Revision-Date: /d; s/^"POT-Creation-Date: .*/"POT-Creation-Date: 2026-01-01 00:00+0000\\n"/' \
		$(LOCALE)/*/LC_MESSAGES/*.po
	for domain in shocklab report; do $(BIN)/pybabel compile -D $$domain -d $(LOCALE); done

bench: $(STAMP)
	$(BIN)/python benchmarks/run_all.py

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache frontend/node_modules frontend/dist
