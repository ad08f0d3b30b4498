"""Experiments: several runs played, learned from and compared as one design.

:mod:`harecap.runs` plays one config into one run directory. This package strings runs
together: an experiment plan (:mod:`~harecap.experiments.plan`, a YAML file) names the ReCAP
baselines and the libraries to learn; :func:`~harecap.experiments.experiment.run_experiment`
plays one baseline's stages, :func:`~harecap.experiments.protocol.run_plan` every baseline of a
plan, and the analyses that replay libraries over runs (library audits, risk-coverage curves)
live here too.
"""
