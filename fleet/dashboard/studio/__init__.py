"""The BT studio's server side: what the in-browser designer cannot do alone.

The editor, its undo history and its debug-mode simulation run in the browser (``static/studio.js`` and
``static/btsim.js``). This package turns BehaviorTree.CPP v4 XML into the editor's JSON document and back
with ``robot_agent.bt.xml_io``, validates it with the same checks as ``btfleet bt validate``, and exports
SVG and TikZ with ``robot_agent.bt.render`` (``app.make_app``).
"""
