"""Experiments: training runs over arms and seeds, resumable, in parallel; their analysis."""
