"""Benchmarks of rgsc (``make bench``): see ``benchmarks/bench.py``."""
