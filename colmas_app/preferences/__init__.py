"""User preferences by inverse reinforcement learning (paper §6): weights of the solution features.

``features`` → :mod:`~colmas_app.evaluation.features`; the inner solver → :mod:`.planner`;
the expert → :mod:`.expert`; the alternatives → :mod:`.candidates`; the weight fit → :mod:`.irl`.
"""
