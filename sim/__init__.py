"""The wiring around the planner and the stabilizer, in rooms by kind.

The dependency rule is ``planner`` <- ``stabilizer`` <- ``sim``; inside ``sim``, each room
uses only the rooms above it in this list (one exception: a scenario's push body is
checked against the robot model's bodies, a lazy import):

* :mod:`.config`: scenario files, their bounds, the strategies, the planner's inputs;
* :mod:`.planning`: the planner in its own process, and its records;
* :mod:`.robot`: the robot's model, sensing and controller (wiring of the laws);
* :mod:`.plants`: the two plants a scenario runs on (the two-LIP model, the robot in
  MuJoCo) behind :func:`~pushsim.sim.plants.plant.simulate`;
* :mod:`.outputs`: what a run leaves (summary, figures, trace, Rerun log, video);
* :mod:`.experiments`: many runs (capability, maps, ablations, benchmarks);
* :mod:`.api` (``pushsim.run``) and :mod:`.cli` (``pushsim``).
"""
