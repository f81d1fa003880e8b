"""Benchmarks of rgsc: ``make bench`` (:mod:`benchmarks.bench`), ``make bench-quick``
(``benchmarks/quick_wallclock.py``)."""
