"""Benchmarks: each prints one JSON line last (speed is measured here, never by timed tests)."""
