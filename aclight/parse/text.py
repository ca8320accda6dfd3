"""Bytes of a cdb log -> text chunks that end on a line boundary.

cdb writes ANSI (cp1252) by default and UTF-16LE with a BOM after `.logopen /u`; a log may
also be UTF-8 (with or without BOM) when a shell redirected it. Line ends are CRLF. Chunks
are decoded incrementally, so memory stays flat however long the log is.
"""

from __future__ import annotations

import codecs

CHUNK_BYTES = 1 << 22


def sniff_encoding(head: bytes) -> tuple[str, int]:
    """(codec name, BOM length) for the first bytes of a log."""
    if head.startswith(codecs.BOM_UTF16_LE):
        return "utf-16-le", 2
    if head.startswith(codecs.BOM_UTF16_BE):
        return "utf-16-be", 2
    if head.startswith(codecs.BOM_UTF8):
        return "utf-8", 3
    sample = head[:4096]
    if len(sample) >= 4:
        odd_nuls = sample[1::2].count(0)
        even_nuls = sample[0::2].count(0)
        # ASCII text in UTF-16 without a BOM: every other byte is NUL.
        if odd_nuls > 0.4 * (len(sample) // 2) and even_nuls < 0.05 * (len(sample) // 2):
            return "utf-16-le", 0
        if even_nuls > 0.4 * (len(sample) // 2) and odd_nuls < 0.05 * (len(sample) // 2):
            return "utf-16-be", 0
    try:
        sample.decode("utf-8")
    except UnicodeDecodeError as exc:
        if exc.start < len(sample) - 3:  # not merely a character cut at the sample's end
            return "cp1252", 0
    return "utf-8", 0


SNIFF_BYTES = 4096
"""How much of a file the encoding is chosen from, unless the input goes quiet first."""


RAW_PAD = 1024
"""Zero bytes kept after a chunk's bytes (``Decoder.raw``, the bulk reader's buffer): a
reader of bytes may look that far past the start of the chunk's last line."""
_LINE_SAFE = ("utf-8", "cp1252")
"""Encodings in which byte 0x0A is a newline and never part of another character, even in
a malformed sequence: their bytes can be cut at line ends and each piece decoded alone."""


class Decoder:
    """Incremental bytes -> text, split on the last line end. CRLF is left as it is: the
    parser takes one CR off each line where it reads it (folding it here cost a pass over
    every byte).

    In an encoding of `_LINE_SAFE` the bytes are cut at their last newline and only whole
    lines are decoded, in one call; ``raw`` then holds the bytes of the text last returned
    (the same characters when that text is ASCII) and RAW_PAD zero bytes after them, so a
    reader of bytes need not encode the text again. They lie in a buffer kept from feed
    to feed (a fresh one each time costs its page faults): ``raw`` holds until the next
    feed."""

    def __init__(self) -> None:
        self.encoding: str | None = None
        self._decoder: codecs.IncrementalDecoder | None = None
        self._head = b""
        self._tail = ""
        self._held = b""  # a line-safe encoding's bytes after the last newline
        self._ended = False  # the last feed was the final one
        self._pool = bytearray()
        self.raw: memoryview | None = None

    def feed(self, data: bytes, final: bool = False) -> str:
        """Text of every complete line so far (each ending in "\\n")."""
        self.raw = None
        if self._decoder is None:
            self._head += data
            if len(self._head) < SNIFF_BYTES and not final:
                return ""
            data, self._head = self._head, b""
            self.encoding, bom = sniff_encoding(data)
            self._decoder = codecs.getincrementaldecoder(self.encoding)(errors="replace")
            data = data[bom:]
        if self.encoding in _LINE_SAFE:
            return self._whole_lines(data, final)
        text = self._tail + self._decoder.decode(data, final)
        cut = text.rfind("\n") + 1
        self._tail = text[cut:]
        return text[:cut]

    def _whole_lines(self, data: bytes, final: bool) -> str:
        self._ended = final
        if final:
            data = self._held + data
            cut = data.rfind(b"\n") + 1
            self._held = data[cut:]
            return data[:cut].decode(self.encoding, "replace")
        cut = data.rfind(b"\n") + 1
        if not cut:
            self._held += data
            return ""
        held, n = len(self._held), len(self._held) + cut
        if len(self._pool) < n + RAW_PAD:
            self._pool = bytearray(max(n + RAW_PAD, 2 * len(self._pool)))
        pool = self._pool
        pool[:held] = self._held
        pool[held:n] = memoryview(data)[:cut]
        pool[n : n + RAW_PAD] = bytes(RAW_PAD)
        self._held = data[cut:]
        self.raw = memoryview(pool)[: n + RAW_PAD]
        return str(self.raw[:n], self.encoding, "replace")

    def settle(self) -> str:
        """The input has gone quiet before SNIFF_BYTES arrived (a live log between two
        breakpoint hits): choose the encoding from what has, and return the text of its
        complete lines. Only bytes up to the last line end are decoded, so no character is
        cut; with no line end yet, or when those bytes alone would read as another
        encoding, nothing is settled and the bytes wait."""
        if self._decoder is not None or not self._head:
            return ""
        held = self._head
        encoding, bom = sniff_encoding(held)
        cut = _after_last_line_end(held, encoding, bom)
        if cut <= bom or sniff_encoding(held[:cut])[0] != encoding:
            return ""
        self._head = b""
        return self.feed(held[:cut], final=True) + self.feed(held[cut:])

    @property
    def partial(self) -> str:
        """The last, unfinished line (no line end yet), less a CR that may be half a CRLF."""
        tail = self._tail
        if self._held:  # as an incremental decoder has it: a character cut short waits
            decoder = codecs.getincrementaldecoder(self.encoding)(errors="replace")
            tail = decoder.decode(self._held, self._ended)
        return tail.removesuffix("\r")


def _after_last_line_end(data: bytes, encoding: str, bom: int) -> int:
    """The offset just past the last line end of ``data`` in ``encoding`` (0 if none)."""
    if encoding not in ("utf-16-le", "utf-16-be"):
        return data.rfind(b"\n") + 1
    end = b"\n\x00" if encoding == "utf-16-le" else b"\x00\n"
    at = data.rfind(end)
    while at >= 0 and (at - bom) % 2:
        at = data.rfind(end, 0, at + 1)
    return at + 2 if at >= 0 else 0


def excerpt(text: str, limit: int = 40) -> str:
    """``repr(text)``, cut to ``limit`` characters of it when longer, saying how long it was:
    a message quotes what it complains of, never all of a 50 MB value."""
    if len(text) <= limit:
        return repr(text)
    return f"{text[:limit]!r}... ({len(text):,} characters)"


def cut(text: str, limit: int = 80) -> str:
    """``text`` unquoted, cut like :func:`excerpt`."""
    if len(text) <= limit:
        return text
    return f"{text[:limit]}... ({len(text):,} characters)"
