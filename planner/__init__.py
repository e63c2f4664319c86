"""Gait planner: analytical DCM and the simultaneous ZMP/footstep QP (Kamioka et al. 2018).

Depends on nothing else in pushsim (the dependency rule: planner <- stabilizer <- sim).
"""
