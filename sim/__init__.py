"""MuJoCo simulation, sensors, IK, planner plumbing, logging, CLI and scenario loading."""
