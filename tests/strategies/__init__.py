"""Hypothesis strategies shared by the tests and the fuzz bench (bench/fuzz.py)."""
