# btfleet: `make test` runs the whole suite, `make demo` runs the main job.
# Both create .venv and install into it when it is missing or stale.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.btfleet-installed

.PHONY: test demo lint format schemas bench bytecode clean

$(STAMP): pyproject.toml constraints.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -c constraints.txt -e '.[dev]'
	touch $(STAMP)

# An editable install leaves our modules uncompiled, and with PYTHONDONTWRITEBYTECODE set (as on the
# shared machines) every robot process would compile them again at start-up: compile them once.
bytecode: $(STAMP)
	$(PY) -m compileall -q -j 0 protocol robot_agent station world_server fleet cli.py

test: $(STAMP) bytecode
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(PY) -m pytest -q

demo: $(STAMP) bytecode
	$(PY) cli.py run --results runs/demo-$$(date +%Y%m%d-%H%M%S)  # paper, 3 robots, 2 stations, 2 tasks each, lockstep

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

format: $(STAMP)
	$(VENV)/bin/ruff format .
	$(VENV)/bin/ruff check --fix .

schemas: $(STAMP)
	$(VENV)/bin/btfleet protocol schema --out protocol/schemas

bench: $(STAMP) bytecode
	for b in bench/*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .ruff_cache
