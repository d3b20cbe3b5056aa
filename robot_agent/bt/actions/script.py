"""Script and ScriptCondition: run the script in ``code`` on the node's blackboard scope.

``Script`` always succeeds (its value is ignored); ``ScriptCondition`` succeeds when the value is true.
The code is parsed when the tree is built (a syntax error is a load error) and again only if a
``{key}`` gives it new text.
"""

from __future__ import annotations

from ..leaves import Action, Condition
from ..ports import input_port
from ..scripting import Environment, Script
from ..status import FAILURE, SUCCESS


class _Scripted:
    _script: Script | None = None  # parsed again only when ``code`` gives new text

    def _load(self) -> Script:
        text = self.get_input("code")
        if self._script is None or self._script.text != text:
            self._script = Script(text)
        return self._script

    def compile(self, tree) -> None:
        super().compile(tree)
        self._env = Environment(self.blackboard, tree.enums)


class ScriptAction(_Scripted, Action):
    type_id = "Script"
    ports = (input_port("code", str, description="the script to run"),)

    def tick(self) -> int:
        self._load()(self._env)
        return SUCCESS


class ScriptCondition(_Scripted, Condition):
    type_id = "ScriptCondition"
    ports = (input_port("code", str, description="a script whose value is true or false"),)

    def tick(self) -> int:
        return SUCCESS if self._load().check(self._env) else FAILURE
