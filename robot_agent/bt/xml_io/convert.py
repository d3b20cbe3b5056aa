"""BehaviorTree.CPP version 3 files to version 4, with the renames BehaviorTree.CPP's
``convert_v3_to_v4.py`` applies:

* ``<root>`` gets ``BTCPP_format="4"``;
* ``SequenceStar`` becomes ``SequenceWithMemory`` (compact ``<SequenceStar>`` and explicit
  ``<Control ID="SequenceStar">``), and the typo ``RetryUntilSuccesful`` ``RetryUntilSuccessful``;
* a version 3 ``<SubTree>`` (no remapping unless told) becomes a version 4 ``<SubTree>`` whose every port
  ``p="key"`` is the remapping ``p="{key}"``, and ``__shared_blackboard="true"`` becomes
  ``_autoremap="1"`` (a warning: the behaviour may change);
* ``<SubTreePlus>`` becomes ``<SubTree>``, its ``__autoremap`` ``_autoremap``.

A version 3 attribute named like a version 4 script directive (``_skipIf`` ...) is a warning: version 4
reads it as a script. A file is version 3 when it says ``BTCPP_format="3"``, or says no format and uses
a construct only version 3 has (``SubTreePlus``, ``SequenceStar``, ``__shared_blackboard``, ``__autoremap``).
"""

from __future__ import annotations

from ..scripting.conditions import ATTRIBUTES
from .parse import Elem

RENAMES = {"SequenceStar": "SequenceWithMemory", "RetryUntilSuccesful": "RetryUntilSuccessful"}
_V3_ONLY_TAGS = {"SubTreePlus", "SequenceStar"}
_V3_ONLY_ATTRS = {"__shared_blackboard", "__autoremap"}


def _walk(elem: Elem):
    yield elem
    for child in elem.children:
        yield from _walk(child)


def is_v3(root: Elem) -> bool:
    fmt = root.attrs.get("BTCPP_format")
    if fmt is not None:
        return fmt.strip() == "3"
    for elem in _walk(root):
        if elem.tag in _V3_ONLY_TAGS or _V3_ONLY_ATTRS & set(elem.attrs):
            return True
        if elem.tag == "Control" and elem.attrs.get("ID") in _V3_ONLY_TAGS:
            return True
    return False


def _true(text: str) -> bool:
    return text.strip().lower() in ("yes", "true", "t", "1")


def convert_v3(root: Elem, file: str = "<string>") -> list[str]:
    """Turn a version 3 element tree into version 4 in place; returns the warnings (``FILE:LINE: text``)."""
    warnings: list[str] = []
    root.attrs["BTCPP_format"] = "4"
    in_models = set()
    for models in (e for e in root.children if e.tag == "TreeNodesModel"):
        in_models.update(id(e) for e in _walk(models))
    for elem in _walk(root):
        if id(elem) in in_models:
            continue
        if elem.tag in RENAMES:
            elem.tag = RENAMES[elem.tag]
        elif elem.tag in ("Control", "Decorator", "Action") and elem.attrs.get("ID") in RENAMES:
            elem.attrs["ID"] = RENAMES[elem.attrs["ID"]]
        if elem.tag == "SubTree":
            converted: dict[str, str] = {}
            for key, value in elem.attrs.items():
                if key == "__shared_blackboard":
                    if _true(value):
                        warnings.append(
                            f"{file}:{elem.line}: __shared_blackboard is deprecated: using _autoremap instead "
                            "(some behaviour may change)"
                        )
                        converted["_autoremap"] = "1"
                elif key in ("ID", "name"):
                    converted[key] = value
                else:
                    converted[key] = value if value.startswith("{") else f"{{{value}}}"
            elem.attrs = converted
        elif elem.tag == "SubTreePlus":
            elem.tag = "SubTree"
            elem.attrs = {("_autoremap" if k == "__autoremap" else k): v for k, v in elem.attrs.items()}
        for key in elem.attrs:
            if key in ATTRIBUTES:
                warnings.append(
                    f"{file}:{elem.line}: <{elem.tag}> has a port {key!r}, which version 4 reads as a script"
                )
    return warnings
