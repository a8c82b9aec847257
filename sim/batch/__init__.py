"""Sweeps: sweep files, many buses in one MjModel, chunked execution and the results table.

``python -m sim.batch`` is ``sim/batch/__main__.py``.
"""
