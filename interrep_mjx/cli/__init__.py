"""Command-line programs: ``train`` (train.py), ``evaluate`` (eval.py). Each has ``main(argv)``."""
