"""The command line: ``stlreward robustness`` and ``stlreward demo``."""
