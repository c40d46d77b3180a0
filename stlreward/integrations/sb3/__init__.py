"""Stable-Baselines3 integration (replay buffers, callbacks, learners)."""
