"""The two plants a scenario runs on, behind one interface (:func:`.plant.simulate`).

* :mod:`.plant`: what both share (gait and planner options of a scenario, a run's records);
* :mod:`.lip`: the paper's Fig. 5 error model, a desired LIP and an actual LIP pushed;
* :mod:`.wholebody`: the robot in MuJoCo at 1 kHz with its controller at 500 Hz;
* :mod:`.health` and :mod:`.spool`: what a run records per tick (fall analysis; on disk).
"""
