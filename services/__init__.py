"""The services of the PIGI system: planner, scorer, renderer, and the `pigi` CLI."""
