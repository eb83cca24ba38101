"""Labelled plan-feasibility datasets."""
