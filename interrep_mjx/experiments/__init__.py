"""Experiment drivers that reproduce the paper's results (``python -m interrep_mjx.experiments.table1``)."""
