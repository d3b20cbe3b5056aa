"""The tokenizer of BehaviorTree.CPP 4's script language (``src/script_tokenizer.cpp``).

Identifiers may start with ``@`` (the root blackboard); strings are single-quoted; numbers are decimal,
real (``3.14``, ``3e-2``) or hex (``0x1F``); a malformed number (``65.``, ``3foo``) is an error token,
so the script is refused when it is parsed, not when it runs.
"""

from __future__ import annotations

from dataclasses import dataclass

TWO_CHAR = {"..", "&&", "||", "==", "!=", "<=", ">=", ":=", "+=", "-=", "*=", "/="}
ONE_CHAR = set("+-*/&|^~!<>=?:();")
STRING, INTEGER, REAL, BOOLEAN, NAME, OP, ERROR, END = "str", "int", "real", "bool", "name", "op", "error", "end"


@dataclass(frozen=True)
class Token:
    kind: str
    text: str
    pos: int


def _ident_start(c: str) -> bool:
    return c.isascii() and (c.isalpha() or c in "_@")


def _ident_char(c: str) -> bool:
    return c.isascii() and (c.isalnum() or c == "_")


def _hex(c: str) -> bool:
    return c in "0123456789abcdefABCDEF"


def _garbage(src: str, i: int) -> int:
    while i < len(src) and (_ident_char(src[i]) or src[i] == "."):
        i += 1
    return i


def _number(src: str, i: int) -> tuple[int, str]:
    """Scan a number starting at ``i``: (end, kind)."""
    n = len(src)
    if src[i] == "0" and i + 1 < n and src[i + 1] in "xX":
        i += 2
        bad = i >= n or not _hex(src[i])
        while i < n and _hex(src[i]):
            i += 1
        if i < n and (src[i] == "." or _ident_char(src[i])):
            return _garbage(src, i), ERROR
        return i, ERROR if bad else INTEGER
    kind = INTEGER
    while i < n and src[i].isdigit():
        i += 1
    if i < n and src[i] == ".":
        if i + 1 < n and src[i + 1] == ".":
            pass  # "65.." is 65 then the concatenation operator
        elif i + 1 < n and src[i + 1].isdigit():
            kind = REAL
            i += 1
            while i < n and src[i].isdigit():
                i += 1
        else:
            return _garbage(src, i + 1), ERROR
    if i < n and src[i] in "eE":
        kind = REAL
        i += 1
        if i < n and src[i] in "+-":
            i += 1
        if i >= n or not src[i].isdigit():
            return i, ERROR
        while i < n and src[i].isdigit():
            i += 1
    if i < n and _ident_start(src[i]):
        while i < n and _ident_char(src[i]):
            i += 1
        return i, ERROR
    return i, kind


def tokenize(src: str) -> list[Token]:
    """The tokens of ``src``, ending with an ``END`` token."""
    out: list[Token] = []
    i, n = 0, len(src)
    while i < n:
        c = src[i]
        if c in " \t\n\r":
            i += 1
            continue
        start = i
        if c == "'":
            end = src.find("'", i + 1)
            if end < 0:
                out.append(Token(ERROR, src[start:], start))
                i = n
            else:
                out.append(Token(STRING, src[start + 1 : end], start))
                i = end + 1
            continue
        if c.isascii() and c.isdigit():
            i, kind = _number(src, i)
            out.append(Token(kind, src[start:i], start))
            continue
        if _ident_start(c):
            i += 1
            while i < n and _ident_char(src[i]):
                i += 1
            text = src[start:i]
            out.append(Token(BOOLEAN if text in ("true", "false") else NAME, text, start))
            continue
        if src[i : i + 2] in TWO_CHAR:
            out.append(Token(OP, src[i : i + 2], start))
            i += 2
            continue
        out.append(Token(OP if c in ONE_CHAR else ERROR, c, start))
        i += 1
    out.append(Token(END, "", i))
    return out
