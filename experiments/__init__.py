"""Experiments: typed configs, the CLI, runners, calibration scripts and reports."""
