"""Benchmarks run by ``mjpath bench NAME``: each module has ``run() -> dict`` and ``main()``."""
