"""The one-step reader of `ACL1 mem` records against the grammar, written out line by line."""

from __future__ import annotations

import re

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from aclight.parse.stream import RECORD_PAD, _decode_mem_records

_MEM = re.compile(r"ACL1 mem ([0-9a-fA-F]{8})((?: [0-9a-fA-F]{8}){1,64})\r?")
_HEX = "0123456789abcdefABCDEF"


def by_the_grammar(text: str):
    """What the reader must make of `text`, one line at a time: None when any mem record is
    not `ACL1 mem `, an address and 1 to 64 dwords of eight hex digits each after one
    blank, and nothing else but a CR; else its lines, the others' numbers and texts, and
    the mem records' addresses, counts and dwords."""
    lines = text.split("\n")[:-1]
    other, texts, addresses, counts, words = [], [], [], [], []
    for i, line in enumerate(lines):
        if not line.startswith("ACL1 mem "):
            other.append(i)
            texts.append(line)
            continue
        m = _MEM.fullmatch(line)
        if m is None:
            return None
        dwords = m.group(2).split()
        addresses.append(int(m.group(1), 16))
        counts.append(len(dwords))
        words += [int(d, 16) for d in dwords]
    if not counts:
        return None
    return len(lines), other, texts, addresses, counts, words


def read(text: str):
    got = _decode_mem_records(text)
    if got is None:
        return None
    n, other, texts, addresses, counts, words = got
    return n, other, texts, addresses.tolist(), counts.tolist(), words.tolist()


# away from world_lights: no record can run from one light's slot into the next
_ADDRESS = st.integers(0x00100000, 0x001FFFFF).map(lambda a: a * 4)
_TOKEN = st.text(alphabet=_HEX, min_size=8, max_size=8)
_RECORD = st.tuples(_ADDRESS, st.lists(_TOKEN, min_size=1, max_size=64)).map(
    lambda r: f"ACL1 mem {r[0]:08x} " + " ".join(r[1])
)
_OTHER = st.sampled_from(["ACL1 begin DrawEnvCell", "ACL1 end DrawEnvCell", "ACL1 end x"])


@st.composite
def runs(draw):
    """A run of record lines, LF or CRLF, some of them damaged in one byte after their
    `ACL1 mem ` (a digit, a blank, a CR, a tab, a letter, or a byte dropped or doubled)."""
    lines = draw(st.lists(_RECORD | _OTHER, min_size=1, max_size=30))
    if not any(l.startswith("ACL1 mem ") for l in lines):
        lines.append(draw(_RECORD))
    end = draw(st.sampled_from(["\n", "\r\n"]))
    for _ in range(draw(st.integers(0, 2))):
        mem = [i for i, l in enumerate(lines) if l.startswith("ACL1 mem ")]
        i = draw(st.sampled_from(mem))
        at = draw(st.integers(9, len(lines[i]) - 1))
        how = draw(st.sampled_from(["put", "drop", "double"]))
        byte = draw(st.sampled_from(list("0aF g\t\r?x")))
        line = lines[i]
        if how == "put":
            line = line[:at] + byte + line[at + 1 :]
        elif how == "drop":
            line = line[:at] + line[at + 1 :]
        else:
            line = line[:at] + line[at] + line[at:]
        lines[i] = line
    return "".join(l + end for l in lines)


@settings(max_examples=400, deadline=None)
@given(runs())
def test_the_one_step_reader_reads_as_the_grammar(text):
    assert read(text) == by_the_grammar(text)


@settings(max_examples=100, deadline=None)
@given(runs(), st.integers(0, 64))
def test_records_at_the_end_of_a_buffer_read_alike(text, extra):
    # the reader looks past a short last line by as much as the longest line of the run:
    # given a chunk's buffer with no more than RECORD_PAD bytes after the run (and junk
    # there), it must still read what the grammar says, or leave the run to the careful path
    raw = text.encode("ascii")
    buf = np.full(len(raw) + RECORD_PAD + extra, ord("7"), np.uint8)
    buf[: len(raw)] = np.frombuffer(raw, np.uint8)
    ends = np.flatnonzero(buf[: len(raw)] == 10)
    starts = np.concatenate([[0], ends[:-1] + 1])
    got = _decode_mem_records(text, buf, starts, ends)
    want = by_the_grammar(text)
    if got is None:
        assert want is None
    else:
        n, other, texts, addresses, counts, words = got
        assert (n, other, texts, addresses.tolist(), counts.tolist(), words.tolist()) == want


def test_a_clean_run_is_read_in_one_step():
    text = "ACL1 begin x\n" + "".join(
        f"ACL1 mem {0x400000 + 0x100 * k:08x} " + " ".join(f"{k * 65 + j:08X}" for j in range(k + 1)) + "\r\n"
        for k in range(64)
    ) + "ACL1 end x\n"
    got = read(text)
    assert got is not None and got == by_the_grammar(text)
    assert got[4] == list(range(1, 65))  # every count from 1 to 64
