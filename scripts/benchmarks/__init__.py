"""Benchmark functions: each module has ``run() -> dict`` and ``main()``; see scripts/bench.py."""
