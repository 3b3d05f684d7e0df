"""Runnable experiments and the ``bha`` command line; each experiment writes a results folder."""
