"""The planner in its own OS process (the paper's Fig. 6) and its per-re-plan records.

* :mod:`.planner_process`: the planner process, its client, lockstep and realtime modes;
* :mod:`.runlog`: each re-plan and each accepted plan, in typed columns.
"""
