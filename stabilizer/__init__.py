"""Stabilizing controller: inclination error (36) and model/virtual ZMP (37, 38).

May import :mod:`planner` types, never :mod:`sim`.
"""
