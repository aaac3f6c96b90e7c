"""Batch runs: a study repeated over a grid, a table of cases or samples of its uncertain inputs, on executors."""
