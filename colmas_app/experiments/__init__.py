"""Experiments on top of the engine: headless runs, fixed-plan evaluation, strategy comparisons.

The engine never imports this package; it imports the engine.
"""
