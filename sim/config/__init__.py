"""Configuration: scenario files and their validation, the bounds, the strategies, the data.

* :mod:`.scenario`: TOML -> typed, validated, immutable :class:`~.scenario.Scenario`;
* :mod:`.bounds`: the physical bound of every input, with its reason;
* :mod:`.strategy`: the push-recovery strategies (the paper's hierarchy and its ablations);
* :mod:`.resources`: where the packaged robot model and built-in scenarios live.
"""
