"""The package's case studies, each a package built on :mod:`stlreward.experiments`' public API.

Each holds its config, its training and evaluation, its report, and its ``CASE_STUDY``, which
the registry (:mod:`stlreward.experiments.registry`) finds by name. A case study of your own
is built the same way (docs/adding_a_case_study.md).
"""
