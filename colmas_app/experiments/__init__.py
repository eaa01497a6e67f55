"""Experiments on top of the engine: headless runs, fixed-plan evaluation, strategy comparisons, and
studies swept over a dask cluster (:mod:`colmas_app.experiments.sweep`).

The engine never imports this package; it imports the engine.
"""
