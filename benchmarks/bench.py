"""Benchmarks of mtbsim: run ``python benchmarks/bench.py`` (same table as ``mtbsim bench``)."""

import sys

from bench_table import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
