"""Writes the parser's fuzz findings as small files (run from the repository root:
``python tests/fuzz_cases/make_cases.py``).

Each ``base-*.log`` is two to five lights cut out of a fixture, with the counts edited so the
base parses with no diagnostic; each case is its base with the one corruption ``aclight
fuzz`` found doing damage. ``tests/test_fuzz.py`` says what the parser should do with each.
"""

from __future__ import annotations

from pathlib import Path

FIXTURES = Path("captures/fixtures")
OUT = Path("tests/fuzz_cases")
HIT = "0:000> g\nBreakpoint 0 hit\n"


def lines(name: str) -> list[str]:
    return FIXTURES.joinpath(name).read_text(encoding="utf-8").split("\n")


def write(name: str, body: list[str], head: str = "") -> None:
    OUT.joinpath(name).write_text(head + "\n".join(body) + "\n", encoding="utf-8", newline="\n")


def bases() -> None:
    # dd rows: the world (2 static lights, no dynamic), static lights 0 and 1 in order and reversed
    dd = lines("dd-rows.log")
    world = [line.replace("00000003", "00000002") for line in dd[26:44]]
    dynamic = ["0:000> dd 0086a848 L1", "0086a848  00000000"]
    s0, s1 = dd[46:61], dd[61:76]
    assert s0[0].startswith("0:000> dd 008673a8") and s1[0].startswith("0:000> dd 00867484")
    write("base-dd.log", world + dynamic + s0 + s1, HIT)
    write("base-dd-reordered.log", world + dynamic + s1 + s0, HIT)

    # dq rows, the same two lights
    dq = lines("dq-rows.log")
    world = [line.replace("008673a0  00000003`00000000", "008673a0  00000002`00000000")
                 .replace("0086a848  00000001`00000002", "0086a848  00000001`00000000") for line in dq[26:46]]
    q0, q1 = dq[46:61], dq[61:76]
    assert q0[0].startswith("0:000> dq 008673a8") and q1[0].startswith("0:000> dq 00867484")
    write("base-dq.log", world + q0 + q1, HIT)

    # ACL1 records: one DrawEnvCell frame, and the same with dynamic light 1 recorded first
    frame = lines("printf-records.log")[8:20]
    assert frame[0] == "ACL1 begin DrawEnvCell" and frame[-1] == "ACL1 end DrawEnvCell"
    d0, d1 = frame[7], frame[8]
    assert d0.startswith("ACL1 mem 0086a84c") and d1.startswith("ACL1 mem 0086a928")
    write("base-mem.log", frame)
    write("base-mem-reordered.log", frame[:7] + [d1, d0] + frame[9:])

    # dd rows of static light 0 and 1, then a dt of static light 0 (mixed-forms: CRLF kept)
    mixed = lines("mixed-forms.log")
    world = [line.replace("00000003", "00000002") for line in mixed[62:80]]
    dynamic = ["0:000> dd 0086a848 L1\r", "0086a848  00000000\r"]
    rows, dt0 = mixed[82:112], mixed[157:216]
    assert rows[0].startswith("0:000> dd 008673a8") and dt0[0].startswith("0:000> dt acclient!RenderLight 008673a8")
    write("base-dd-then-dt.log", world + dynamic + rows + dt0, HIT.replace("\n", "\r\n"))

    # dt: the world at -r1 (2 static lights, no dynamic), static lights 0 and 1 at -r3
    body = lines("prompts-x86.log")[17:178]
    assert body[0] == "1:001> g" and body[43].startswith("1:001:x86> dt acclient!RenderLight 008673a8")
    write("base-dt.log", [line.replace("num_static_lights : 0n3", "num_static_lights : 0n2")
                              .replace("num_dynamic_lights : 0n2", "num_dynamic_lights : 0n0") for line in body])


def case(name: str, base: str, old: str, new: str) -> None:
    text = OUT.joinpath(base).read_text(encoding="utf-8")
    assert text.count(old) == 1, (name, old)
    OUT.joinpath(name).write_text(text.replace(old, new), encoding="utf-8", newline="\n")


def record_of(base: str, address: str) -> list[str]:
    text = OUT.joinpath(base).read_text(encoding="utf-8")
    return next(line for line in text.split("\n") if line.startswith(f"ACL1 mem {address}")).split(" ")


def cut_dword(words: list[str], n: int, mark: str) -> str:
    """The record with its dword ``n`` cut in two by ``mark`` (words 0-2: ACL1 mem ADDR)."""
    word = words[3 + n]
    return " ".join(words[:3 + n] + [word[:4] + mark + word[4:]] + words[4 + n:])


def cases() -> None:
    case("dd-extra-token.log", "base-dd.log", "00867448  00000000 3f800000 42d90000 43034000",
         "00867448  00000000 3f800000 3f800000 42d90000 43034000")
    case("dd-formfeed-spills-into-next-light.log", "base-dd-reordered.log", "00867478  40800000 cdcdcdcd 41033d66",
         "00867478  4080000\f0 cdcdcdcd 41033d66")
    case("dd-extra-token-in-the-last-row-spills.log", "base-dd-reordered.log", "00867478  40800000 cdcdcdcd 41033d66",
         "00867478  40800000 cdcdcdcd 41033d66 00000001")
    case("dq-extra-token.log", "base-dq.log", "008673a8  00000000`00000000 00000000`00000000",
         "008673a8  00000000`00000000 12345678`9abcdef0 00000000`00000000")
    s0 = record_of("base-mem.log", "008673a8")
    case("mem-formfeed-in-a-dword.log", "base-mem.log", " ".join(s0), cut_dword(s0, 30, "\f"))
    case("mem-extra-token.log", "base-mem.log", " ".join(s0), " ".join(s0[:33] + ["00000000"] + s0[33:]))
    d0 = record_of("base-mem-reordered.log", "0086a84c")
    case("mem-formfeed-spills-into-next-light.log", "base-mem-reordered.log", " ".join(d0), cut_dword(d0, 30, "\f"))
    case("dd-em-dash-in-a-word-then-dt.log", "base-dd-then-dt.log", "00867408  00000000 00000000 ffffffff a9b40105",
         "00867408  00000000 00000\u2014000 ffffffff a9b40105")
    case("dt-echo-deleted.log", "base-dt.log", "1:001:x86> dt acclient!RenderLight 00867484 -r3\n", "")


if __name__ == "__main__":
    bases()
    cases()
