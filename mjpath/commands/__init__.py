"""One module per ``mjpath`` verb, each with ``main(argv) -> int``."""
