# Developer shortcuts (the README's commands are the reference).
.PHONY: install test quick lint format bench
install:
	python3 -m pip install -e ".[test]"
test:
	python3 -m pytest
quick:
	python3 -m pytest -m "not slow"
lint:
	python3 -m ruff check . && python3 -m ruff format --check .
format:
	python3 -m ruff format .
bench:
	python3 benchmarks/bench_solver.py
