"""The simulated user: the hidden reward and everything that reads it.

It demonstrates (Boltzmann-rational draws, demos.py), draws the scenes where its preference
matters, answers the learner's queries, judges the learner's plans (validation) and scores
learned rewards in the test scenes (evaluation.py). It may use the learner's code (a plan is
the learner's to make); no learning package (algorithm, features, asking, IRL, planning, the
language model) may import it, and the domains import neither side: import-linter's contracts
in pyproject.toml say so and `make lint` checks them.
"""
