"""Benchmarks and timing studies (`make bench`): outside the installed runtime, run from the
repository's root (`python -m bench`, `python -m bench.stalls`)."""
