"""``btfleet experiment paper``: the dissertation's chapter 4, from training curves to the report.

``runs`` spawns ``btfleet run`` per cell and reads the results; ``curves`` and ``retrain`` train and
retrain CIDs; ``baselines`` computes the centralized optimal and greedy plans; ``tables``, ``figures`` and
``report`` write the results; ``paper`` ties them together.
"""
