# adavlg: the two commands a newcomer needs are `make demo` and `make test`.
PYTHON ?= python3.11
VENV   := .venv
PY     := $(VENV)/bin/python
PIP    := $(VENV)/bin/pip
STAMP  := $(VENV)/.installed
BUF    := node_modules/.bin/buf

.PHONY: setup demo test lint protos check-protos buf-lint buf-breaking release-contract compose-check up clean

$(STAMP): pyproject.toml clients/python/pyproject.toml
	@command -v $(PYTHON) >/dev/null || { echo "need $(PYTHON)"; exit 1; }
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PIP) install -q --upgrade pip
	# torch first, pinned: the CPU build lies on disk; anything looser pulls CUDA wheels.
	$(PIP) install -q "torch==2.13.0"
	$(PIP) install -q -e clients/python -e ".[dev]"
	touch $(STAMP)

setup: $(STAMP)

$(BUF):
	npm install --no-audit --no-fund --silent @bufbuild/buf@1.76.0

demo: setup
	$(VENV)/bin/adavlg demo

test: setup
	$(PY) -m pytest -q tests

lint: setup $(BUF)
	$(VENV)/bin/ruff check .
	$(BUF) lint
	$(BUF) breaking --against $(RELEASED_CONTRACT)
	$(PY) -m services.runtime.protogen --check

protos: setup
	$(PY) -m services.runtime.protogen

check-protos: setup
	$(PY) -m services.runtime.protogen --check

buf-lint: $(BUF)
	$(BUF) lint

# The wire contract must stay compatible with the released one (DESIGN.md §3): a released
# client keeps working against every later gateway. `make release-contract` records a new
# release deliberately.
RELEASED_CONTRACT := proto/released/adavlg-v1.binpb

buf-breaking: $(BUF)
	$(BUF) breaking --against $(RELEASED_CONTRACT)

release-contract: $(BUF)
	$(BUF) build -o $(RELEASED_CONTRACT)

compose-check:
	docker-compose -f docker-compose.yml config -q

up: setup
	$(VENV)/bin/adavlg up

clean:
	rm -rf $(VENV) node_modules .adavlg .pytest_cache .ruff_cache
