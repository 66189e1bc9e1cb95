"""Shared core used by every chapter: configs, seeding, run directories, logging, evaluation, plotting.

The core knows no chapter: chapters import from here, never the other way round.
"""
