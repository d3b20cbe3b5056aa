"""``btfleet chaos``: runs a scenario while it injects faults (loss, kills, hangs, restarts), then checks
the fleet's invariants from the stations' stores and the events (``harness``)."""
