"""What an evaluation row records of how its planner drew (`EvaluateConfig.draws`), and what
a row made before a field was recorded drew with: refinement seed 0, the Oracle on its own
Baseline's labels, every draw on a plan's first try, no early retries."""

ROW_DRAWS = {"refine_seed": 0, "labels_given": False, "first_draws": None, "early_retries": False}


def row_draws(row: dict) -> dict:
    """A row's draws, with the defaults of rows from before a field."""
    return {name: row.get(name, default) for name, default in ROW_DRAWS.items()}
