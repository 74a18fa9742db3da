"""Benchmarks behind ``depthnav bench``: they measure and report, never assert timings."""
