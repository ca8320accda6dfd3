"""The decoder of a log's bytes: cut into whole lines, whatever the pieces it is fed."""

from __future__ import annotations

import codecs

from hypothesis import given, settings
from hypothesis import strategies as st

from aclight.parse.text import RAW_PAD, Decoder

# bytes a log may hold: text, line ends, and the bytes a UTF-8 decoder trips on (a lead
# byte with no continuation, a stray continuation, cp1252's holes) next to a newline
_PIECES = st.sampled_from(
    [b"a", b"0:000> ", b"\n", b"\r\n", b"\r", b"\xe2\x82\xac", b"\xe2\x82", b"\xe2", b"\x80",
     b"\xc3\xa9", b"\x81", b"\x8d", b"\xff", b"\x00", b" "]
)


def _incremental(encoding: str, pieces: list[bytes]) -> tuple[str, str]:
    """What an incremental decoder makes of the pieces: the text of every whole line, and
    the last line's text (less a CR that may be half a CRLF)."""
    decoder = codecs.getincrementaldecoder(encoding)(errors="replace")
    text = "".join(decoder.decode(p) for p in pieces) + decoder.decode(b"", True)
    cut = text.rfind("\n") + 1
    return text[:cut], text[cut:].removesuffix("\r")


@settings(max_examples=300, deadline=None)
@given(
    encoding=st.sampled_from(["utf-8", "cp1252"]),
    body=st.lists(_PIECES, max_size=60),
    cuts=st.lists(st.integers(0, 200), max_size=6),
)
def test_whole_lines_read_as_an_incremental_decoder_reads_them(encoding, body, cuts):
    # a sniffed head first, so the encoding is the one asked for, then the body in pieces
    head = ("x" * 4095 + "\n").encode()
    if encoding == "cp1252":
        head = b"\xe9" + head[1:]  # not UTF-8 in the sniffed bytes: read as cp1252
    data = b"".join(body)
    bounds = sorted({0, len(data), *(c for c in cuts if c <= len(data))})
    pieces = [head] + [data[a:b] for a, b in zip(bounds, bounds[1:])]

    decoder = Decoder()
    got = []
    for piece in pieces:
        text = decoder.feed(piece)
        if decoder.raw is not None:  # the bytes of exactly that text, then zeros
            raw = bytes(decoder.raw)
            assert raw[-RAW_PAD:] == bytes(RAW_PAD)
            assert raw[:-RAW_PAD].decode(encoding, "replace") == text
            if text.isascii():
                assert raw[:-RAW_PAD] == text.encode("ascii")
        got.append(text)
    assert decoder.encoding == encoding
    before_end = decoder.partial
    got.append(decoder.feed(b"", final=True))

    lines, last = _incremental(encoding, pieces)
    assert "".join(got) == lines
    assert decoder.partial == last
    # before the end, a character cut short at the end of the input waits
    waiting = codecs.getincrementaldecoder(encoding)(errors="replace")
    text = "".join(waiting.decode(p) for p in pieces)
    assert before_end == text[text.rfind("\n") + 1 :].removesuffix("\r")


def test_utf16_is_decoded_incrementally_and_gives_no_bytes():
    decoder = Decoder()
    data = codecs.BOM_UTF16_LE + ("0:000> g\r\n" * 500 + "half").encode("utf-16-le")
    text = decoder.feed(data[:3001]) + decoder.feed(data[3001:]) + decoder.feed(b"", final=True)
    assert decoder.encoding == "utf-16-le"
    assert text == "0:000> g\r\n" * 500
    assert decoder.partial == "half"
    assert decoder.raw is None
