"""The robot's side of the loop: its model, what it senses, and its controller's wiring.

* :mod:`.model`: the E2-DR-class MJCF, loaded, and its facts;
* :mod:`.conventions`: MuJoCo / Pinocchio / Rerun conventions, converted in one place;
* :mod:`.realism`: sensor noise, latency, model error (what a real robot faces);
* :mod:`.sensors` -> :mod:`.estimator`: what the controller may read, and the CoM from it;
* :mod:`.walker`: the desired side (gait clock, plan in force, feet, desired model),
  shared with the two-LIP model;
* :mod:`.swing`: swing-foot trajectories; :mod:`.ik`: whole-body IK (mink, Pinocchio);
* :mod:`.controller`: one control tick wired from the above and the laws of
  :mod:`pushsim.stabilizer`.
"""
