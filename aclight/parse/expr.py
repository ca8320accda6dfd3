"""The address expressions a `dt` or `dd` command line may carry.

cdb's default (MASM) evaluator reads bare numbers as hex (`008673a8`), knows the prefixes
`0x`, `0n` (decimal), `0t` (octal), `0y` (binary), module-qualified symbols and + - * /;
`@@c++(...)` switches to C++ syntax, where `&Render::world_lights.static_lights[3]` names a
slot. Values that need the live process (`poi(...)`, registers) cannot be known from a log:
the evaluator answers None for them.
"""

from __future__ import annotations

import re

from .. import layouts

_TOKEN = re.compile(
    r"\s*(?:(?P<num>0[xX][0-9a-fA-F`]+|0[nN]\d+|0[tT][0-7]+|0[yY][01]+|[0-9a-fA-F`]+\b)"
    r"|(?P<cpp>@@c\+\+\s*\(|@@\s*\()"
    r"|(?P<masm>@@masm\s*\()"
    r"|(?P<name>[A-Za-z_$@][\w$@!:]*(?:\[\d+\])?)"
    r"|(?P<op>[-+*/()]))",
    re.ASCII,  # int() would read other scripts' digits: 0n\u0663 is no address
)
_BLANK = re.compile(r"\s*\Z")

MAX_NESTING = 50
"""Parentheses, signs and @@ switches nested deeper are refused: an address is a few levels
deep, and each level is a few frames of Python's recursion (limit 1000)."""


class _Unknown(Exception):
    pass


def _number(text: str) -> int:
    t = text.replace("`", "")
    low = t.lower()
    if low.startswith("0x"):
        return int(t[2:], 16)
    if low.startswith("0n"):
        return int(t[2:], 10)
    if low.startswith("0t"):
        return int(t[2:], 8)
    if low.startswith("0y"):
        return int(t[2:], 2)
    return int(t, 16)


def _cpp_address(body: str) -> int:
    """`&[module!]Render::world_lights[.member[[i]]]...` -> address, through the layouts."""
    text = body.strip()
    if not text.startswith("&"):
        raise _Unknown
    parts = re.split(r"\.", text[1:].strip())
    symbol = layouts.resolve_symbol(parts[0])
    if symbol is None:
        raise _Unknown
    struct, address = symbol
    for part in parts[1:]:
        m = re.fullmatch(r"(\w+)(?:\[([0-9]+)\])?", part.strip(), re.ASCII)
        if not m or struct not in layouts.STRUCTS:
            raise _Unknown
        member = next((x for x in layouts.STRUCTS[struct] if x.name == m.group(1)), None)
        if member is None:
            raise _Unknown
        index = int(m.group(2) or 0)
        if index >= member.count:
            raise _Unknown
        size = 4 if member.kind in layouts.SCALARS else layouts.SIZES[member.kind]
        address += member.offset + index * size
        struct = member.kind
    return address


class _Parser:
    def __init__(self, text: str, depth: int = 0) -> None:
        self.text = text
        self.pos = 0
        self.depth = depth

    def peek(self) -> re.Match[str] | None:
        if self.pos >= len(self.text) or _BLANK.match(self.text, self.pos):
            return None
        m = _TOKEN.match(self.text, self.pos)
        if not m:
            raise _Unknown
        return m

    def take(self) -> re.Match[str]:
        m = self.peek()
        if m is None:
            raise _Unknown
        self.pos = m.end()
        return m

    def expr(self) -> int:
        value = self.term()
        while (m := self.peek()) and m.group("op") in ("+", "-"):
            self.take()
            rhs = self.term()
            value = value + rhs if m.group("op") == "+" else value - rhs
        return value

    def term(self) -> int:
        value = self.unary()
        while (m := self.peek()) and m.group("op") in ("*", "/"):
            self.take()
            rhs = self.unary()
            if m.group("op") == "*":
                value *= rhs
            elif rhs == 0:
                raise _Unknown
            else:
                value //= rhs
        return value

    def unary(self) -> int:
        if self.depth >= MAX_NESTING:
            raise _Unknown
        self.depth += 1
        try:
            return self._unary()
        finally:
            self.depth -= 1

    def _unary(self) -> int:
        m = self.take()
        if m.group("op") == "-":
            return -self.unary()
        if m.group("op") == "+":
            return self.unary()
        if m.group("op") == "(" or m.group("masm") is not None:
            # `@@masm(...)` is MASM already: read in place, like parentheses (cutting out
            # its text first would rescan the rest of the line at every level)
            value = self.expr()
            if self.take().group("op") != ")":
                raise _Unknown
            return value
        if m.group("num") is not None:
            return _number(m.group("num"))
        if m.group("cpp") is not None:
            depth, start = 1, self.pos
            while self.pos < len(self.text) and depth:
                depth += {"(": 1, ")": -1}.get(self.text[self.pos], 0)
                self.pos += 1
            if depth:
                raise _Unknown
            return _cpp_address(self.text[start : self.pos - 1])
        if m.group("name") is not None:
            symbol = layouts.resolve_symbol(m.group("name"))
            if symbol is None:
                raise _Unknown
            return symbol[1]
        raise _Unknown

    def whole(self) -> int:
        value = self.expr()
        if self.peek() is not None:
            raise _Unknown
        return value


def evaluate(text: str) -> int | None:
    """The address `text` names, or None when only the live process could tell."""
    try:
        value = _Parser(text).whole()
    except (_Unknown, ValueError):
        return None
    return value if 0 <= value <= 0xFFFFFFFFFFFFFFFF else None
