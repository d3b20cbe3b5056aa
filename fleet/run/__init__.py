"""``btfleet run``: one scenario end to end.

``scenario`` reads the scenario file, ``generate`` lays out stations, robots and tasks on a map,
``runner`` starts the processes through ``fleet.launch`` and watches them, ``observer`` turns the fleet's
traffic into events, and ``results`` and ``progress`` write and print what happened.
"""
