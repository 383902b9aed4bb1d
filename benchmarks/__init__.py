"""The benchmark scripts, each measuring afd_bench against a peer; ``python -m benchmarks``
runs them all and prints one table of ratios (see ``__main__``).
"""
