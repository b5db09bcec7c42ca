"""`python -m bench`: the benchmark (bench.bench)."""

from bench.bench import main

if __name__ == "__main__":
    raise SystemExit(main())
