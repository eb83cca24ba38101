"""Evaluation: Baseline, PIGI and Oracle on held-out problems (`pigi evaluate`)."""
