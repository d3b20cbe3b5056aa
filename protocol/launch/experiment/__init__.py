"""`btfleet experiment paper`: the orchestration half (spawning `btfleet run`, reading results, figures, report).

Only ``protocol`` is imported here; the CID training and the centralized baselines live in
``robot_agent.experiments`` and cli.py wires the two.
"""
