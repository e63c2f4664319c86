"""Gait planner: analytical DCM and the simultaneous ZMP/footstep QP (Kamioka et al. 2018).

Depends on nothing else in pushsim (DESIGN.md, layout).
"""
