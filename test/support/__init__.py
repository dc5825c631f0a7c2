"""Test-only helpers shared by tests and benchmarks (not installed)."""
