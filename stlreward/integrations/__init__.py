"""Integrations of stlreward with learning libraries."""
