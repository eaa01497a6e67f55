"""Experiments over many runs: studies swept over a dask cluster (:mod:`colmas_app.experiments.sweep`)."""
