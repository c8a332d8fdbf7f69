"""Evaluation: protocols, statistics, reports, plots, rendering."""
