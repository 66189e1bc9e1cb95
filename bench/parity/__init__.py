"""Parity benchmarks: our baselines and environments against OmniSafe 0.5.0 / Safety-Gymnasium 1.0.

The reference side runs in its own virtual environment (``setup_reference_venv.sh``); the drivers here
run in this package's venv and talk to it through subprocesses and ``.npz``/``.csv`` files.
"""
