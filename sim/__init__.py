"""The wiring: scenarios, the two plants, the robot's controller, the planner process, outputs.

* :mod:`.scenario` (TOML -> validated config), :mod:`.resources` (the packaged model and
  scenarios), :mod:`.api` (``pushsim.run``), :mod:`.cli` (``pushsim``);
* :mod:`.plant`: what both plants share and :func:`~pushsim.sim.plant.simulate`;
  :mod:`.lip` (the paper's two-LIP error model) and :mod:`.wholebody` (the robot in
  MuJoCo);
* the robot's controller, :mod:`.controller`: :mod:`.sensors` -> :mod:`.estimator` ->
  :mod:`pushsim.stabilizer` -> :mod:`.swing` + :mod:`.ik`, with :mod:`.walker` (gait
  clock, plans, desired model) and :mod:`.planner_process`;
* :mod:`.outputs` (summary, figures, trace, Rerun log, video) and :mod:`.experiments`
  (capability, ablations, benchmarks).
"""
