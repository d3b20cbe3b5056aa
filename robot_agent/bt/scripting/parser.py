"""A Pratt parser for BehaviorTree.CPP 4's script language, compiling to Python closures.

Binding powers, associativity and the chained comparisons are ``src/script_parser.cpp``'s:
assignment (``:= = += -= *= /=``, non-associative) < ternary ``?:`` < ``||`` < ``&&`` < comparisons
(chainable: ``1 < x < 3``) < ``| ^`` < ``&`` < ``+ - ..`` < ``* /`` < prefix ``- ~ !``. A script is one or
more statements separated by ``;``; it returns the value of the last. Each expression becomes a function
``fn(env) -> value`` so running a script costs no tree walk of ours.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from .tokens import BOOLEAN, END, ERROR, INTEGER, NAME, OP, REAL, STRING, Token, tokenize
from .values import ScriptError, copy_into, is_number, same, text_to_number, to_bool, to_int, to_text

Expr = Callable[[Any], Any]
ASSIGN = {":=", "=", "+=", "-=", "*=", "/="}
COMPARE = {"==", "!=", "<", ">", "<=", ">="}
_BP = {"?": 4, "||": 6, "&&": 8, "|": 12, "^": 12, "&": 14, "+": 16, "-": 16, "..": 16, "*": 18, "/": 18}
_BP.update(dict.fromkeys(ASSIGN, 2))
_BP.update(dict.fromkeys(COMPARE, 10))
PREFIX_BP = 20


class ScriptSyntaxError(ValueError):
    """A script that does not parse; the text says where."""


def _left_bp(tok: Token) -> int:
    return _BP.get(tok.text, -1) if tok.kind == OP else -1


class _Parser:
    def __init__(self, tokens: list[Token]) -> None:
        self.tokens = tokens
        self.i = 0

    def peek(self) -> Token:
        return self.tokens[self.i]

    def advance(self) -> Token:
        tok = self.tokens[self.i]
        if tok.kind != END:
            self.i += 1
        return tok

    def statements(self) -> list[tuple[Expr, str | None]]:
        out = []
        while self.peek().kind != END:
            out.append(self.expr(0))
            while self.peek().text == ";" and self.peek().kind == OP:
                self.advance()
        return out

    def prefix(self) -> tuple[Expr, str | None]:
        """An operand; the second item is the blackboard key when the operand is a bare name."""
        tok = self.advance()
        if tok.kind == OP and tok.text in ("-", "~", "!"):
            operand, _ = self.expr(PREFIX_BP)
            return _unary(tok.text, operand), None
        if tok.kind == OP and tok.text == "(":
            inner = self.expr(0)
            close = self.advance()
            if close.text != ")" or close.kind != OP:
                raise ScriptSyntaxError(f"parse error at position {close.pos}: expected ')' (got {close.text!r})")
            return inner[0], None
        if tok.kind == BOOLEAN:
            value = 1.0 if tok.text == "true" else 0.0
            return (lambda env: value), None
        if tok.kind == INTEGER:
            ivalue = int(tok.text, 16) if tok.text[:2] in ("0x", "0X") else int(tok.text)
            return (lambda env: ivalue), None
        if tok.kind == REAL:
            fvalue = float(tok.text)
            return (lambda env: fvalue), None
        if tok.kind == STRING:
            svalue = tok.text
            return (lambda env: svalue), None
        if tok.kind == NAME:
            return _name(tok.text), tok.text
        if tok.kind == ERROR:
            raise ScriptSyntaxError(f"invalid token {tok.text!r} at position {tok.pos}")
        raise ScriptSyntaxError(f"expected an operand at position {tok.pos} (got {tok.text!r})")

    def expr(self, min_bp: int) -> tuple[Expr, str | None]:
        left = self.prefix()
        while True:
            tok = self.peek()
            lbp = _left_bp(tok)
            if lbp < 0 or lbp < min_bp:
                return left
            if tok.text in ASSIGN:
                self.advance()
                if left[1] is None:
                    raise ScriptSyntaxError(f"position {tok.pos}: the left of {tok.text!r} is not a blackboard entry")
                right, _ = self.expr(0)
                return _assign(left[1], tok.text, right), None
            if tok.text == "?":
                self.advance()
                then, _ = self.expr(0)
                colon = self.advance()
                if colon.text != ":" or colon.kind != OP:
                    raise ScriptSyntaxError(f"parse error at position {colon.pos}: expected ':' in a ternary")
                other, _ = self.expr(4)
                return _ternary(left[0], then, other), None
            if tok.text in COMPARE:
                ops, operands = [], [left[0]]
                while self.peek().kind == OP and self.peek().text in COMPARE:
                    ops.append(self.advance().text)
                    operands.append(self.expr(11)[0])
                left = (_compare(ops, operands), None)
                continue
            self.advance()
            right, _ = self.expr(lbp + 1)
            left = (_binary(tok.text, left[0], right), None)


def compile_script(text: str) -> list[Expr]:
    """The statements of ``text`` as functions; ``ScriptSyntaxError`` if it does not parse or is empty."""
    statements = _Parser(tokenize(text)).statements()
    if not statements:
        raise ScriptSyntaxError("empty script")
    return [fn for fn, _ in statements]


# ---- the expressions ------------------------------------------------------------------------------------
def _name(key: str) -> Expr:
    def fn(env) -> Any:
        enums = env.enums
        if enums and key in enums:
            return float(enums[key])
        try:
            return env.blackboard.get(key)
        except KeyError:
            raise ScriptError(f"variable not found: {key}") from None

    return fn


def _unary(op: str, operand: Expr) -> Expr:
    def fn(env) -> Any:
        v = operand(env)
        if isinstance(v, str):
            raise ScriptError("invalid operator for a string")
        if not is_number(v):
            raise ScriptError(f"{op} needs a number")
        if op == "-":
            return -float(v)
        if op == "~":
            return float(~int(v))
        return float(not v)

    return fn


def _binary(op: str, lhs: Expr, rhs: Expr) -> Expr:
    def fn(env) -> Any:
        a, b = lhs(env), rhs(env)
        if is_number(a) and is_number(b):
            if op == "+":
                return float(a) + float(b)
            if op == "-":
                return float(a) - float(b)
            if op == "*":
                return float(a) * float(b)
            if op == "/":
                if float(b) == 0.0:
                    return float("nan") if float(a) == 0.0 else float("inf") * (1 if float(a) > 0 else -1)
                return float(a) / float(b)
            if op in ("&", "|", "^"):
                try:
                    x, y = to_int(a), to_int(b)
                except ScriptError:
                    raise ScriptError("binary operators need integer operands") from None
                return float(x & y if op == "&" else x | y if op == "|" else x ^ y)
            if op in ("&&", "||"):
                try:
                    x, y = to_bool(a), to_bool(b)
                except ScriptError:
                    raise ScriptError("logic operators need operands that are booleans") from None
                return float(x and y) if op == "&&" else float(x or y)
            if op == "..":
                raise ScriptError("operation not permitted: .. joins strings")
        if isinstance(a, str) and isinstance(b, str) and op == "+":
            return a + b
        texts = (isinstance(a, str) or isinstance(b, str)) and (is_number(a) or isinstance(a, str))
        if op == ".." and texts and (is_number(b) or isinstance(b, str)):
            return to_text(a) + to_text(b)
        raise ScriptError(f"operation not permitted: {type(a).__name__} {op} {type(b).__name__}")

    return fn


def _holds(op: str, a, b) -> bool:
    if op == "==":
        return same(a, b) if isinstance(a, float) else a == b
    if op == "!=":
        return not (same(a, b) if isinstance(a, float) else a == b)
    if op == "<":
        return a < b
    if op == ">":
        return a > b
    if op == "<=":
        return a <= b
    return a >= b


def _compare(ops: list[str], operands: list[Expr]) -> Expr:
    def fn(env) -> Any:
        a = operands[0](env)
        for op, rhs in zip(ops, operands[1:], strict=True):
            b = rhs(env)
            if is_number(a) and is_number(b):
                ok = _holds(op, float(a), float(b))
            elif isinstance(a, str) and isinstance(b, str):
                ok = _holds(op, a, b)
            elif isinstance(a, str) and is_number(b):
                ok = _holds(op, text_to_number(a, env.enums), float(b))
            elif is_number(a) and isinstance(b, str):
                ok = _holds(op, float(a), text_to_number(b, env.enums))
            else:
                raise ScriptError(f"cannot compare a {type(a).__name__} with a {type(b).__name__}")
            if not ok:
                return 0.0
            a = b
        return 1.0

    return fn


def _ternary(cond: Expr, then: Expr, other: Expr) -> Expr:
    def fn(env) -> Any:
        v = cond(env)
        valid = (bool(v) or text_to_number(v, None) != 0.0) if isinstance(v, str) else float(v) != 0.0
        return then(env) if valid else other(env)

    return fn


def _assign(key: str, op: str, rhs: Expr) -> Expr:
    def fn(env) -> Any:
        bb = env.blackboard
        exists = key in bb
        if not exists and op != ":=":
            raise ScriptError(f"the blackboard entry [{key}] does not exist yet: use := to create it")
        value = rhs(env)
        old = bb.get(key) if exists else None
        if op in (":=", "="):
            if old is None:
                new = value
            elif isinstance(value, str) and not isinstance(old, str):
                if not is_number(old):
                    raise ScriptError(f"entry [{key}]: a string cannot be converted to {type(old).__name__}")
                new = text_to_number(value, env.enums)
            else:
                new = copy_into(value, old)
        else:
            if old is None:
                raise ScriptError(f"the left operand of {op} is not initialized")
            if is_number(value):
                if not is_number(old):
                    raise ScriptError(f"{op} needs a number in entry [{key}]")
                x, y = float(old), float(value)
                result = x + y if op == "+=" else x - y if op == "-=" else x * y if op == "*=" else _div(x, y)
                new = copy_into(result, old)
            elif op == "+=":
                new = copy_into(to_text(old) + value, old)
            else:
                raise ScriptError(f"operator {op} is not supported for strings")
        bb.set(key, new)
        return new

    return fn


def _div(x: float, y: float) -> float:
    if y == 0.0:
        return float("nan") if x == 0.0 else float("inf") * (1 if x > 0 else -1)
    return x / y
