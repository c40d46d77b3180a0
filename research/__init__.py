"""The research record of stlreward's case studies: analyses of finished run folders.

Everything here reads what ``stlreward experiment`` and ``stlreward sweep`` leave in their run
folders (``eval.csv``, ``validation.csv``, ``result.json``, ``policy.pt``) and prints the tables
the results pages (``docs/results/``) publish. It uses only the package's public API, so it
lives beside the package rather than in it: a user of stlreward needs none of it. Each analysis
is a function that returns its rows, and ``python -m research COMMAND`` prints them::

    python -m research by-step runs/quadrotor-design --every 1000000
    python -m research selection runs/quadrotor-design
    python -m research offsets runs/quadrotor-design

``research/ablations/`` holds the quadrotor ablation as sweep files (``stlreward sweep``).
"""
