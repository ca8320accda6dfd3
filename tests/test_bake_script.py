"""aclight/data/scripts/bake_vertices.cdb, checked without a live client.

Two kinds of check. Static ones read the script as cdb would: every command string is
unescaped level by level (a breakpoint's command string holds breakpoints of its own), and
each command list is split into statements. They assert the script only reads (the only
commands are bp, .if/.elsif/.else, .for, .printf, r on $t pseudo-registers and gc), that every
breakpoint's command list ends by resuming, that quotes, braces and parentheses balance, that
the vtable slots match the ID3DXBaseMesh order, and the header rules of the other scripts.

Then a small interpreter for exactly that cdb subset runs the script's own command strings
against a made-up client: a ConstructMesh call, bakes that do and do not happen, one-shot
breakpoints left over, a hit on another mesh. What the script prints goes through aclight's
parser, which must find the cell, its vertices, normals, diffuse colours and triangles.
The made-up client follows the same reading of the decompilation as the script, so this
checks the script's logic and its output format, not the client's layout.
"""

from __future__ import annotations

import re
import struct
from pathlib import Path

import pytest

from aclight.parse import read_text

def _script_path() -> Path:
    """Where the project keeps the script: its own lookup first (the scripts have moved
    between captures/scripts/ and the package's data folder), then the old folder."""
    try:
        from aclight.scripts import get_script

        path = get_script("bake_vertices").path
        if path.exists():
            return path
    except Exception:  # noqa: BLE001 - an older or half-moved tree: fall back below
        pass
    return Path(__file__).resolve().parent.parent / "captures" / "scripts" / "bake_vertices.cdb"


SCRIPT = _script_path()

# IUnknown, then ID3DXBaseMesh, then ID3DXMesh, in declaration order (d3dx9mesh.h)
VTABLE = [
    "QueryInterface", "AddRef", "Release",
    "DrawSubset", "GetNumFaces", "GetNumVertices", "GetFVF", "GetDeclaration",
    "GetNumBytesPerVertex", "GetOptions", "GetDevice", "CloneMeshFVF", "CloneMesh",
    "GetVertexBuffer", "GetIndexBuffer", "LockVertexBuffer", "UnlockVertexBuffer",
    "LockIndexBuffer", "UnlockIndexBuffer", "GetAttributeTable", "ConvertPointRepsToAdjacency",
    "ConvertAdjacencyToPointReps", "GenerateAdjacency", "UpdateSemantics",
    "LockAttributeBuffer", "UnlockAttributeBuffer", "Optimize", "OptimizeInplace",
    "SetAttributeTable",
]
SLOT = {name: i for i, name in enumerate(VTABLE)}

ALLOWED_COMMANDS = {"bp", ".if", ".for", ".printf", "r", "gc"}
RESUMES = {"g", "gc"}
# other scripts keep state in these across hits: bake_vertices.cdb must leave them alone
FOREIGN_REGISTERS = {5, 15, 17, 18, 19}


# -- reading cdb command text ----------------------------------------------------------------
def unescape(raw: str) -> str:
    """A command string's content, one level down: \\\\ -> \\ and \\" -> "."""
    out, i = [], 0
    while i < len(raw):
        if raw[i] == "\\" and i + 1 < len(raw) and raw[i + 1] in '\\"':
            out.append(raw[i + 1])
            i += 2
        else:
            out.append(raw[i])
            i += 1
    return "".join(out)


def end_of_string(text: str, start: int) -> int:
    """Index just past the quoted string that opens at text[start] == '"'."""
    i = start + 1
    while i < len(text):
        if text[i] == "\\":
            i += 2
            continue
        if text[i] == '"':
            return i + 1
        i += 1
    raise AssertionError(f"unterminated string: {text[start:start + 60]!r}")


def end_of_group(text: str, start: int) -> int:
    """Index just past the (...) or {...} group opening at text[start], strings skipped."""
    pairs = {"(": ")", "{": "}"}
    stack, i = [pairs[text[start]]], start + 1
    while stack:
        if i >= len(text):
            raise AssertionError(f"unbalanced {text[start]!r}: {text[start:start + 60]!r}")
        c = text[i]
        if c == '"':
            i = end_of_string(text, i)
            continue
        if c in pairs:
            stack.append(pairs[c])
        elif c in ")}":
            assert c == stack.pop(), f"mismatched {c!r} in {text[start:start + 80]!r}"
        i += 1
    return i


def split_top(text: str, sep: str) -> list[str]:
    """Split at sep outside strings, parentheses and braces."""
    parts, depth, i, last = [], 0, 0, 0
    while i < len(text):
        c = text[i]
        if c == '"':
            i = end_of_string(text, i)
            continue
        if c in "({":
            depth += 1
        elif c in ")}":
            depth -= 1
            assert depth >= 0, f"unbalanced {c!r} in {text!r}"
        elif c == sep and depth == 0:
            parts.append(text[last:i])
            last = i + 1
        i += 1
    assert depth == 0, f"unbalanced brackets in {text!r}"
    parts.append(text[last:])
    return [p.strip() for p in parts if p.strip()]


def statements(text: str) -> list[str]:
    return split_top(text, ";")


def command_name(stmt: str) -> str:
    m = re.match(r"(\.[a-z]+|[a-z]+)", stmt)
    assert m, f"not a command: {stmt!r}"
    word = m.group(1)
    return "bp" if re.fullmatch(r"bp\d*", word) else word


def if_chain(stmt: str) -> list[tuple[str | None, str]]:
    """[(condition or None for .else, block)] of an .if/.elsif/.else statement."""
    branches, i = [], 0
    while i < len(stmt):
        m = re.match(r"\s*(\.if|\.elsif|\.else)\b\s*", stmt[i:])
        assert m, f"junk after a block: {stmt[i:]!r}"
        assert (m.group(1) == ".if") == (i == 0), f"misplaced {m.group(1)} in {stmt!r}"
        i += m.end()
        cond = None
        if m.group(1) != ".else":
            assert stmt[i] == "(", f"no condition after {m.group(1)}: {stmt[i:]!r}"
            j = end_of_group(stmt, i)
            cond, i = stmt[i + 1:j - 1], j
            i += len(stmt[i:]) - len(stmt[i:].lstrip())
        assert stmt[i] == "{", f"no block: {stmt[i:]!r}"
        j = end_of_group(stmt, i)
        branches.append((cond, stmt[i + 1:j - 1]))
        i = j
        i += len(stmt[i:]) - len(stmt[i:].lstrip())
        if branches[-1][0] is None:
            assert i == len(stmt), f"text after .else: {stmt[i:]!r}"
    return branches


def for_parts(stmt: str) -> tuple[str, str, str, str]:
    i = stmt.index("(")
    j = end_of_group(stmt, i)
    head = split_top(stmt[i + 1:j - 1], ";")
    assert len(head) == 3, stmt
    k = stmt.index("{", j)
    assert stmt[j:k].strip() == "" and end_of_group(stmt, k) == len(stmt), stmt
    return head[0], head[1], head[2], stmt[k + 1:-1]


def bp_parts(stmt: str) -> tuple[str | None, bool, str, str]:
    """(id, one-shot, address expression, command list) of a bp statement."""
    m = re.match(r"bp(\d*)\s+(/1\s+)?", stmt)
    q = stmt.index('"')
    end = end_of_string(stmt, q)
    assert end == len(stmt), f"text after a bp command string: {stmt[end:]!r}"
    return m.group(1) or None, bool(m.group(2)), stmt[m.end():q].strip(), unescape(stmt[q + 1:end - 1])


def printf_parts(stmt: str) -> tuple[str, list[str]]:
    q = stmt.index('"')
    end = end_of_string(stmt, q)
    fmt, rest = stmt[q + 1:end - 1], stmt[end:].strip()
    args = split_top(rest[1:], ",") if rest else []
    assert not rest or rest.startswith(","), stmt
    return fmt, args


def code_lines(text: str) -> list[str]:
    return [l for l in text.splitlines() if not l.startswith("$$")]


def walk(stmts: list[str], level: int, out: list, lists: list) -> None:
    """Every statement and every command list (with its level), recursively."""
    lists.append((level, stmts))
    for s in stmts:
        name = command_name(s)
        out.append((level, name, s))
        if name == ".if":
            for _, block in if_chain(s):
                walk(statements(block), level, out, lists)
        elif name == ".for":
            init, cond, step, body = for_parts(s)
            walk([init, step], level, out, lists)
            walk(statements(body), level, out, lists)
        elif name == "bp":
            walk(statements(bp_parts(s)[3]), level + 1, out, lists)


@pytest.fixture(scope="module")
def text() -> str:
    return SCRIPT.read_text()


@pytest.fixture(scope="module")
def tree(text):
    top = [s for line in code_lines(text) for s in statements(line)]
    out, lists = [], []
    walk(top, 0, out, lists)
    return top, out, lists


def always_resumes(stmts: list[str]) -> bool:
    if not stmts:
        return False
    last = stmts[-1]
    name = command_name(last)
    if name in RESUMES:
        return True
    if name == ".if":
        chain = if_chain(last)
        return chain[-1][0] is None and all(always_resumes(statements(b)) for _, b in chain)
    return False


# -- static checks ---------------------------------------------------------------------------
def test_only_reading_commands(tree):
    _, out, _ = tree
    names = {name for _, name, _ in out}
    assert names <= ALLOWED_COMMANDS, f"commands beyond the read-only set: {names - ALLOWED_COMMANDS}"
    for _, name, stmt in out:
        assert not re.match(r"(e[abdfpquz]?|f|fp)\s", stmt), stmt
        assert ".call" not in stmt and ".writemem" not in stmt and ".shell" not in stmt
        if name == "r":
            assert re.fullmatch(r"r \$t(\d+) = \S.*", stmt), f"not a pseudo-register assignment: {stmt!r}"
            n = int(re.match(r"r \$t(\d+)", stmt).group(1))
            assert 0 <= n <= 19


def test_no_register_but_pseudo_registers_is_assigned(text):
    code = "\n".join(code_lines(text))
    for m in re.finditer(r"\br\s+([@$]?\w+)\s*=", unescape(unescape(unescape(code)))):
        assert re.fullmatch(r"\$t\d+", m.group(1)), m.group(0)
    assert not re.search(r"\br\s+@?(e?ip|e?sp|eax|ebx|ecx|edx|esi|edi|ebp|efl)\b", code, re.I)


def test_pseudo_registers_of_other_scripts_untouched(text):
    used = {int(n) for n in re.findall(r"\$t(\d+)", "\n".join(code_lines(text)))}
    assert not used & FOREIGN_REGISTERS, sorted(used & FOREIGN_REGISTERS)
    assert used <= set(range(20))


def test_every_breakpoint_resumes_and_only_at_the_end(tree):
    top, _, lists = tree
    for level, stmts in lists:
        for s in stmts[:-1]:
            assert command_name(s) not in RESUMES, f"a resume before the end cuts the list: {stmts}"
    for level, name, stmt in tree[1]:
        if name == "bp":
            body = statements(bp_parts(stmt)[3])
            assert always_resumes(body), f"a path of this breakpoint does not resume: {stmt[:120]}"
    assert not any(command_name(s) in RESUMES for s in top), "loading the script must not resume"


def test_breakpoint_nesting_is_as_designed(tree):
    _, out, _ = tree
    bps = [(lvl, bp_parts(s)) for lvl, name, s in out if name == "bp"]
    numbered = {(lvl, p[0], p[2]) for lvl, p in bps if p[0]}
    assert numbered == {(0, "73", "0x0059cfe0"), (0, "78", "0x0059dfa0")}
    assert all(p[1] for lvl, p in bps if lvl > 0), "nested breakpoints must be one-shots (bp /1)"
    assert max(lvl for lvl, _ in bps) == 2


def test_quotes_and_brackets_balance_at_every_level(text, tree):
    for line in code_lines(text):
        assert line.strip(), "blank line: cdb would repeat the last command"
        statements(line)  # raises on an unterminated string or unbalanced bracket
    for _, name, stmt in tree[1]:
        if name == ".printf":
            fmt, _ = printf_parts(stmt)
            assert '"' not in fmt and "{" not in fmt and "}" not in fmt


def test_header_rules(text):
    lines = text.splitlines()
    assert lines[0].startswith("$$")
    for line in lines:
        if line.startswith("$$"):
            assert ";" not in line and '"' not in line, line
    header = "\n".join(l for l in lines if l.startswith("$$"))
    for source in ("Mag-nus/acclient-AI-RE", "D3DPolyRender.c", "CEnvCell.c",
                   "wine-mirror/wine, include/d3dx9mesh.h", "dlls/d3dx9_36/mesh.c"):
        assert source in header, source


def expression_text(name: str, stmt: str) -> str:
    """The expressions of one statement, without nested blocks, command strings or formats."""
    if name == "bp":
        return stmt[:stmt.index('"')]
    if name == ".printf":
        return ", ".join(printf_parts(stmt)[1])
    if name == ".if":
        return " ".join(cond or "" for cond, _ in if_chain(stmt))
    if name == ".for":
        return for_parts(stmt)[1]  # init and step are walked as statements of their own
    return stmt


def test_constants_above_seven_carry_a_radix(tree):
    seen = 0
    for _, name, stmt in tree[1]:
        code = expression_text(name, stmt)
        for tok in re.findall(r"\b(?:0x[0-9a-fA-F]+|0n\d+|\d+)\b", code):
            seen += 1
            if not tok.startswith(("0x", "0n")):
                assert int(tok) <= 7, f"{tok} in {code!r}: give it 0x or 0n"
    assert seen > 100


def test_vtable_slots_follow_the_interface_order(text, tree):
    assert (SLOT["LockVertexBuffer"], SLOT["UnlockVertexBuffer"]) == (15, 16)
    assert (SLOT["LockIndexBuffer"], SLOT["UnlockIndexBuffer"]) == (17, 18)
    assert SLOT["GetNumVertices"] == 5 and SLOT["SetAttributeTable"] == 28
    header = " ".join(l[2:] for l in text.splitlines() if l.startswith("$$"))
    listed = re.search(r"then ID3DXBaseMesh in this order:(.*?)Each method", header, re.S).group(1)
    pairs = re.findall(r"\b(\d+) ([A-Z][A-Za-z]+)\b", listed)
    assert [(int(n), name) for n, name in pairs] == [(i, VTABLE[i]) for i in range(3, 29)]
    documented = re.findall(r"slot (\d+)\s+(\w+)\s+\+0x([0-9a-f]+)", header)
    assert {name for _, name, _ in documented} == {
        "GetNumVertices", "LockVertexBuffer", "UnlockVertexBuffer", "LockIndexBuffer", "UnlockIndexBuffer"}
    for n, name, off in documented:
        assert SLOT[name] == int(n) and int(off, 16) == 4 * int(n), (n, name, off)
    # the three vtable breakpoints of the entry, told apart by what their commands do
    roles = {}
    for lvl, name, stmt in tree[1]:
        if name == "bp" and lvl == 1:
            _, _, addr, body = bp_parts(stmt)
            m = re.fullmatch(r"dwo\(@\$t0 \+ 0x([0-9a-f]+)\)", addr)
            if m:
                role = ("GetNumVertices" if "$t12 = @eax" in body else
                        "LockVertexBuffer" if "dwo(@esp + 0xc)" in body else
                        "UnlockVertexBuffer" if "dwo(@$t11)" in body else None)
                roles[role] = int(m.group(1), 16)
    assert roles == {r: 4 * SLOT[r] for r in ("GetNumVertices", "LockVertexBuffer", "UnlockVertexBuffer")}


def test_cell_layout_offsets_agree(text):
    header = " ".join(l[2:] for l in text.splitlines() if l.startswith("$$"))
    pos = int(re.search(r"pos at\s+cell \+0x([0-9a-f]+)", header).group(1), 16)
    mesh = int(re.search(r"&cell->constructed_mesh \(cell \+0x([0-9a-f]+)\)", header).group(1), 16)
    objcell = int(re.search(r"pos\.objcell_id \(cell \+0x([0-9a-f]+)", header).group(1), 16)
    assert objcell == pos + 4
    code = unescape("\n".join(code_lines(text)))
    # at ConstructMesh's entry: the cell id is read back from &cell->constructed_mesh
    back = re.findall(r"dwo\(@esp \+ 0x20\) - (0x[0-9a-f]+)", code)
    assert len(back) == 2 and set(back) == {hex(mesh - objcell)}, back
    # at the bake: Position + (constructed_mesh - pos) must hold the MeshBuffer
    assert re.findall(r"dwo\(@\$t6 \+ (0x[0-9a-f]+)\) != @\$t7", code) == [hex(mesh - pos)]


def test_both_modes_print_the_same_records(tree):
    _, out, _ = tree
    formats = {}
    for lvl, name, stmt in out:
        if name == "bp" and lvl == 1:
            body = bp_parts(stmt)[3]
            found = [printf_parts(s)[0] for l2, n2, s in _flat(body) if n2 == ".printf"]
            acl = [f for f in found if f.startswith("ACL1 ")]
            if acl:
                formats.setdefault(tuple(acl), []).append(stmt[:40])
    assert len(formats) == 1, f"the modes print different records: {list(formats)}"
    (acl,) = formats
    assert [f.split()[1] for f in acl] == ["begin", "cell", "vtx", "tri", "end"]


def _flat(body: str):
    out, lists = [], []
    walk(statements(body), 1, out, lists)
    return out


# -- running the script against a made-up client ---------------------------------------------
class Resume(Exception):
    pass


class Machine:
    """The cdb subset the script uses: MASM expressions (default radix 16), r on $t
    registers, .if/.elsif/.else, .for, .printf, bp [/1] with command strings, gc."""

    def __init__(self) -> None:
        self.regions: list[tuple[int, bytearray]] = []
        self.t = [0] * 20
        self.eax = 0
        self.esp = 0
        self.bps: dict[int, tuple[str | None, bool, str]] = {}
        self.output: list[str] = []

    # memory
    def map(self, base: int, size: int) -> None:
        self.regions.append((base, bytearray(size)))

    def _where(self, addr: int, n: int):
        for base, buf in self.regions:
            if base <= addr and addr + n <= base + len(buf):
                return buf, addr - base
        return None

    def valid(self, addr: int, n: int) -> int:
        return int(n > 0 and self._where(addr & 0xFFFFFFFF, n) is not None)

    def read(self, addr: int, n: int) -> int:
        where = self._where(addr & 0xFFFFFFFF, n)
        assert where is not None, f"the script reads unmapped memory {addr:#x} (cdb would stop)"
        buf, off = where
        return int.from_bytes(buf[off:off + n], "little")

    def write(self, addr: int, value: int, n: int = 4) -> None:
        buf, off = self._where(addr, n)
        buf[off:off + n] = (value & ((1 << (8 * n)) - 1)).to_bytes(n, "little")

    def push(self, value: int) -> None:
        self.esp -= 4
        self.write(self.esp, value)

    # expressions
    def eval(self, expr: str) -> int:
        toks = re.findall(r"\$vvalid|@\$t\d+|@\$ra|@\w+|0x[0-9a-fA-F]+|0n\d+|[0-9a-fA-F]+\b|"
                          r"[a-z]+|==|!=|<=|>=|[-+*%&()<>,]", expr)
        assert "".join(toks) == re.sub(r"\s+", "", expr), f"cannot read {expr!r}"
        self._toks, self._i = toks, 0
        value = self._binary(0)
        assert self._i == len(toks), f"junk in {expr!r}"
        return value

    LEVELS = [["or"], ["and", "&"], ["==", "!=", "<", "<=", ">", ">="], ["+", "-"], ["*", "%"]]

    def _peek(self):
        return self._toks[self._i] if self._i < len(self._toks) else None

    def _binary(self, level: int) -> int:
        if level == len(self.LEVELS):
            return self._unary()
        left = self._binary(level + 1)
        while self._peek() in self.LEVELS[level]:
            op = self._toks[self._i]
            self._i += 1
            right = self._binary(level + 1)
            left = {
                "or": lambda: left | right, "and": lambda: left & right, "&": lambda: left & right,
                "==": lambda: int(left == right), "!=": lambda: int(left != right),
                "<": lambda: int(left < right), "<=": lambda: int(left <= right),
                ">": lambda: int(left > right), ">=": lambda: int(left >= right),
                "+": lambda: left + right, "-": lambda: left - right,
                "*": lambda: left * right, "%": lambda: left % right,
            }[op]() & 0xFFFFFFFFFFFFFFFF
        return left

    def _unary(self) -> int:
        tok = self._toks[self._i]
        self._i += 1
        if tok == "(":
            v = self._binary(0)
            assert self._toks[self._i] == ")"
            self._i += 1
            return v
        if tok in ("dwo", "wo", "by", "poi", "$vvalid"):
            assert self._toks[self._i] == "("
            self._i += 1
            a = self._binary(0)
            b = None
            if self._toks[self._i] == ",":
                self._i += 1
                b = self._binary(0)
            assert self._toks[self._i] == ")"
            self._i += 1
            if tok == "$vvalid":
                return self.valid(a, b)
            return self.read(a, {"dwo": 4, "poi": 4, "wo": 2, "by": 1}[tok])
        if tok.startswith("@$t"):
            return self.t[int(tok[3:])]
        if tok == "@$ra":
            return self.read(self.esp, 4)  # every @$ra in the script is read at a function entry
        if tok in ("@esp", "@eax"):
            return {"@esp": self.esp, "@eax": self.eax}[tok]
        if tok.startswith("0x"):
            return int(tok, 16)
        if tok.startswith("0n"):
            return int(tok[2:])
        assert re.fullmatch(r"[0-9a-fA-F]+", tok), f"unknown token {tok!r}"
        return int(tok, 16)  # cdb's default radix

    # commands
    def run(self, text: str) -> None:
        for stmt in statements(text):
            self.stmt(stmt)

    def stmt(self, stmt: str) -> None:
        name = command_name(stmt)
        if name == "r":
            m = re.fullmatch(r"r \$t(\d+) = (.+)", stmt)
            self.t[int(m.group(1))] = self.eval(m.group(2))
        elif name == ".if":
            for cond, block in if_chain(stmt):
                if cond is None or self.eval(cond):
                    self.run(block)
                    break
        elif name == ".for":
            init, cond, step, body = for_parts(stmt)
            self.stmt(init)
            while self.eval(cond):
                self.run(body)
                self.stmt(step)
        elif name == ".printf":
            fmt, args = printf_parts(stmt)
            values = [self.eval(a) for a in args]
            specs = re.findall(r"%(?:0\d)?[xd]", fmt)
            assert len(specs) == len(values), f"{len(specs)} conversions, {len(values)} values: {stmt}"
            values = [v & 0xFFFFFFFF for v in values]
            self.output.append(fmt.replace("\\n", "\n") % tuple(values))
        elif name == "bp":
            bp_id, one_shot, addr, body = bp_parts(stmt)
            at = self.eval(addr) & 0xFFFFFFFF
            for a, (other_id, _, _) in list(self.bps.items()):
                if bp_id is not None and other_id == bp_id:
                    del self.bps[a]  # the same number: redefined
            self.bps[at] = (bp_id, one_shot, body)  # the same address: redefined
        elif name == "gc":
            raise Resume
        else:
            raise AssertionError(f"unknown command {stmt!r}")

    def load(self, script: str) -> None:
        for line in code_lines(script):
            self.run(line)

    def reach(self, addr: int) -> None:
        """The client executes addr: a breakpoint there runs its commands, which must resume."""
        if addr not in self.bps:
            return
        bp_id, one_shot, body = self.bps[addr]
        if one_shot:
            del self.bps[addr]
        self.output.append(f"Breakpoint {bp_id or 0} hit\n")
        try:
            self.run(body)
        except Resume:
            return
        raise AssertionError(f"breakpoint at {addr:#x} did not resume")


CELL_ID = 0xA9B40105
CELL = 0x20000000  # the CEnvCell
MESH_BUFFER, MESH, VTBL = 0x21000000, 0x22000000, 0x23000000
VB, IB = 0x24000000, 0x25000000
OTHER_MESH = 0x22100000
STACK_TOP = 0x00180000
SET_STATIC, CONSTRUCT_MESH = 0x0059CFE0, 0x0059DFA0
IN_DRAW_ENV_CELL, IN_UNPACK, IN_BAKE = 0x0059F200, 0x0052D870, 0x0059D010


def fbits(x: float) -> int:
    return struct.unpack("<I", struct.pack("<f", x))[0]


VERTS = [((-2.0, -2.0, 0.0), (0.0, 0.0, 1.0)), ((2.0, -2.0, 0.0), (0.0, 0.0, 1.0)),
         ((2.0, 2.0, 0.0), (0.0, 0.0, 1.0)), ((-2.0, 2.0, 0.0), (0.0, 0.0, 1.0))]
TRIS = [(0, 1, 2), (0, 2, 3)]
BAKED = [0xFF8A6A4F, 0xFF9C7858, 0xFF7F6349, 0xFF6E5840]
QUAT, ORIGIN = (1.0, 0.0, 0.0, 0.0), (110.0, 130.0, 94.0)


def client() -> Machine:
    m = Machine()
    m.map(STACK_TOP - 0x10000, 0x10000)
    m.map(CELL, 0x148)
    m.map(MESH_BUFFER, 0x24)
    m.map(MESH, 0x40)
    m.map(OTHER_MESH, 0x40)
    m.map(VTBL, 4 * len(VTABLE))
    m.map(VB, 44 * len(VERTS))
    m.map(IB, 6 * len(TRIS))
    for i in range(len(VTABLE)):
        m.write(VTBL + 4 * i, 0x10001000 + 0x10 * i)  # the d3dx9 DLL's methods
    m.write(MESH, VTBL)
    m.write(OTHER_MESH, VTBL)
    pos = CELL + 0x54
    m.write(pos + 4, CELL_ID)
    for k, v in enumerate(QUAT):
        m.write(pos + 8 + 4 * k, fbits(v))
    for k, v in enumerate(ORIGIN):
        m.write(pos + 0x3C + 4 * k, fbits(v))
    for i, (p, n) in enumerate(VERTS):
        for k, v in enumerate(p + n):
            m.write(VB + 44 * i + 4 * k, fbits(v))
        m.write(VB + 44 * i + 0x18, 0xFFFFFFFF)  # ConstructMesh writes white
    for i, tri in enumerate(TRIS):
        for k, v in enumerate(tri):
            m.write(IB + 6 * i + 2 * k, v, 2)
    m.esp = STACK_TOP - 0x100
    return m


def construct_mesh(m: Machine, constructed_mesh: int, burn_in: int, build: bool) -> None:
    """D3DPolyRender::ConstructMesh: cdecl, 8 arguments, builds the MeshBuffer."""
    for arg in (constructed_mesh, burn_in, fbits(3.0), 0, 0, 0, 0, 1):
        m.push(arg)
    m.push(IN_UNPACK)
    entry = m.esp
    m.reach(CONSTRUCT_MESH)
    m.esp = entry - 0x9C
    if build:
        nverts, ntris = len(VERTS), len(TRIS)
        m.write(MESH_BUFFER + 0x00, MESH)
        m.write(MESH_BUFFER + 0x08, 0x252)
        m.write(MESH_BUFFER + 0x14, 0xFF)
        m.write(MESH_BUFFER + 0x20, 44 * nverts + 20 * 1 + 6 * ntris)
        m.write(entry - 0x34, IB)
        m.write(entry - 0x48, ntris)
        m.write(entry - 0x18, nverts)
        m.write(entry - 0x5C, MESH)
        m.write(constructed_mesh, MESH_BUFFER)
    m.esp, m.eax = entry + 4, int(build)
    m.reach(IN_UNPACK)
    m.esp += 0x20  # the caller pops the arguments


def method(m: Machine, this: int, slot: int, args: tuple = (), ret: int = IN_BAKE, result: int = 0):
    """A __stdcall ID3DXMesh method the client calls."""
    for a in reversed(args):
        m.push(a)
    m.push(this)
    m.push(ret)
    entry = m.esp
    m.reach(m.read(VTBL + 4 * slot, 4))
    m.esp, m.eax = entry + 4 + 4 * (1 + len(args)), result
    m.reach(ret)


def set_static(m: Machine, mesh_buffer: int, position: int, bake: bool, mesh: int = MESH) -> None:
    """D3DPolyRender::SetStaticLightingVertexColors(MeshBuffer *, Position *), cdecl."""
    m.push(position)
    m.push(mesh_buffer)
    m.push(IN_DRAW_ENV_CELL)
    entry = m.esp
    m.reach(SET_STATIC)
    m.esp = entry - 0x90
    if bake:
        verts = entry - 0x74
        method(m, mesh, SLOT["GetNumVertices"], result=len(VERTS))
        method(m, mesh, SLOT["LockVertexBuffer"], (0, verts))
        m.write(verts, VB)
        for i, colour in enumerate(BAKED):
            m.write(VB + 44 * i + 0x18, colour)
        method(m, mesh, SLOT["UnlockVertexBuffer"])
    m.esp, m.eax = entry + 4, 1
    m.reach(IN_DRAW_ENV_CELL)
    m.esp += 8


def check_cell(capture, triangles=TRIS):
    errors = [d for d in capture.diagnostics if d.severity == "error"]
    assert not errors, errors
    cells = [c for f in capture.frames for c in f.cells]
    assert len(cells) == 1
    cell = cells[0]
    assert cell.cell_id == CELL_ID
    assert cell.placement.rotation == QUAT and cell.placement.origin == ORIGIN
    assert [v.position for v in cell.vertices] == [p for p, _ in VERTS]
    assert [v.normal for v in cell.vertices] == [n for _, n in VERTS]
    assert [v.diffuse for v in cell.vertices] == BAKED
    assert cell.triangles == list(triangles)


@pytest.fixture
def armed(text):
    m = client()
    m.t[10] = CELL_ID
    m.load(text)
    assert m.t[8] == 0 and m.t[10] == CELL_ID and m.t[16] == 1
    assert "armed (automatic)" in m.output[-1]
    return m


def test_automatic_capture_through_the_parser(armed):
    m = armed
    construct_mesh(m, 0x20000F00, 0, build=False)  # an object's mesh: burn_in 0, ignored
    construct_mesh(m, CELL + 0x128, 1, build=True)  # the cell is loaded with the script armed
    assert m.t[13] == IB and m.t[14] == len(TRIS)
    assert any(l.startswith("aclight-info ConstructMesh cell a9b40105") for l in m.output)
    before = len(m.output)
    set_static(m, MESH_BUFFER, CELL + 0x54, bake=False)  # colours cached: nothing to dump
    assert not any(l.startswith("ACL1") for l in m.output[before:])
    method(m, OTHER_MESH, SLOT["GetNumVertices"], result=99)  # a left-over one-shot, other mesh
    method(m, OTHER_MESH, SLOT["LockVertexBuffer"], (0, STACK_TOP - 0x800))
    assert m.t[9] == 0 and m.t[12] == 0
    set_static(m, MESH_BUFFER, CELL + 0x54, bake=True)
    log = "".join(m.output)
    assert log.count("ACL1 begin SetStaticLightingVertexColors") == 1
    assert "aclight-warning" not in log, log
    assert m.t[10] == CELL_ID and m.t[16] == 0 and m.t[11] == 0
    check_cell(read_text(log))
    # budget spent: another bake prints nothing
    set_static(m, MESH_BUFFER, CELL + 0x54, bake=True)
    assert "".join(m.output).count("ACL1 begin") == 1


def test_cell_loaded_before_arming_gets_vertices_and_a_warning(armed):
    m = armed
    m.write(MESH_BUFFER + 0x00, MESH)
    m.write(MESH_BUFFER + 0x08, 0x252)
    m.write(MESH_BUFFER + 0x20, 44 * 4 + 20 + 12)
    m.write(CELL + 0x128, MESH_BUFFER)
    set_static(m, MESH_BUFFER, CELL + 0x54, bake=True)
    log = "".join(m.output)
    assert "no triangles, ConstructMesh of this cell was not seen" in log
    check_cell(read_text(log), triangles=[])


def test_triangles_that_do_not_fit_are_dropped(armed):
    m = armed
    construct_mesh(m, CELL + 0x128, 1, build=True)
    m.write(MESH_BUFFER + 0x20, 44 * 4 + 20 + 12 + 6)  # m_RemoteSizeInBytes no longer adds up
    set_static(m, MESH_BUFFER, CELL + 0x54, bake=True)
    log = "".join(m.output)
    assert "do not fit this mesh" in log
    check_cell(read_text(log), triangles=[])


def test_another_cell_is_left_alone(armed):
    m = armed
    m.write(CELL + 0x58, CELL_ID + 1)
    construct_mesh(m, CELL + 0x128, 1, build=True)
    set_static(m, MESH_BUFFER, CELL + 0x54, bake=True)
    assert not any(l.startswith(("ACL1", "aclight-")) for l in m.output[1:])
    assert m.t[14] == 0 and m.t[9] == 0


def test_manual_mode_prints_the_same_records(text, armed):
    auto = armed
    construct_mesh(auto, CELL + 0x128, 1, build=True)
    set_static(auto, MESH_BUFFER, CELL + 0x54, bake=True)
    m = client()
    for n, v in {10: CELL_ID, 11: VB, 12: len(VERTS), 13: IB, 14: len(TRIS)}.items():
        m.t[n] = v
    m.write(MESH_BUFFER + 0x08, 0x252)
    m.load(text)
    assert m.t[8] == 1
    assert m.output[-1].startswith("aclight bake_vertices.cdb armed: bp73 at 0059cfe0")
    set_static(m, MESH_BUFFER, CELL + 0x54, bake=True)
    records = [l for l in m.output if l.startswith("ACL1")]
    assert records == [l for l in auto.output if l.startswith("ACL1")]
    check_cell(read_text("".join(m.output)))


def test_cell_list_mode(text):
    m = client()
    m.t[16] = 2
    m.load(text)
    m.write(MESH_BUFFER + 0x00, MESH)
    m.write(MESH_BUFFER + 0x08, 0x252)
    set_static(m, MESH_BUFFER, CELL + 0x54, bake=True)
    info = [l for l in m.output if l.startswith("aclight-info SetStaticLightingVertexColors")]
    assert info == [f"aclight-info SetStaticLightingVertexColors cell a9b40105 MeshBuffer 21000000"
                    f" pMesh 22000000 meshFVF 00000252 burnedInStaticLights 00 Position 20000054\n"]
    assert m.t[16] == 1
    assert not any(f.cells for f in read_text("".join(m.output)).frames)
