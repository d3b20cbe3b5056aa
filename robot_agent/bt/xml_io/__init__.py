"""BehaviorTree.CPP v4 XML: load (with file and line in every error), check and save.

Loading reads ``<root BTCPP_format="4" main_tree_to_execute=...>`` with several ``<BehaviorTree ID>``,
``<include path>`` (relative to the including file; cycles are errors), ``<TreeNodesModel>``, compact
(``<MoveBase goal="{g}"/>``) and explicit (``<Action ID="MoveBase"/>``) syntax and ``<SubTree ID>`` with
port remapping and ``_autoremap``. The seed's names (Selector, Invert, Success, Failure) load as
BehaviorTree.CPP's. The result is a ``Document`` of plain ``NodeSpec`` trees; ``check`` validates it
against a registry and ``build`` (in ``builder``) turns it into a runnable ``Tree``.

Saving writes compact syntax, BehaviorTree.CPP's names, every tree inline (includes are flattened) and a
``<TreeNodesModel>`` entry for every node BehaviorTree.CPP does not ship, the seed's Flipper included.
Twins are written as the attribute ``_twin="group"``: BehaviorTree.CPP 4 keeps attributes that start with
an underscore and are not its own as non-port attributes, so the file loads there unchanged.

Modules: ``parse`` (XML to elements to nodes), ``document`` (the model), ``includes`` (``load``/``loads``),
``validate`` (``check``), ``writer`` (``dumps``/``save``).
"""

from .document import Document, NodeSpec, TreeDef
from .includes import load, loads
from .parse import Elem, parse_xml
from .validate import check, models_for
from .writer import dumps, escape, quoteattr, save

__all__ = [
    "Document",
    "Elem",
    "NodeSpec",
    "TreeDef",
    "check",
    "dumps",
    "escape",
    "load",
    "loads",
    "models_for",
    "parse_xml",
    "quoteattr",
    "save",
]
