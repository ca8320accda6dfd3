"""The dt bulk reader and the careful, line-by-line reader agree on every token: the same
value or the same diagnostic, and nothing else in the capture changes."""

import io

from conftest import FIXTURES
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from aclight.parse import FrameStream, capture_of
from aclight.parse import dt as dt_module

BASE = (FIXTURES / "dt-renderlight-r2.log").read_text(encoding="utf-8")

# token classes a float or int field may carry, as cdb and damage print them
FLOATS = ["100", "0.588", "-4.31602e+008", "6.36908e-022", "1e5", ".5", "5.", "+1.5", "-0",
          "1.#QNAN0", "-1.#IND00", "1.#J", "nan", "-nan(ind)", "inf", "1e999", "3.4028236e38",
          "3.40282e+038", "1_00", " 1.5", "1.5 ", "1.5\t", "1.2.3", "1e", "e5", "--1", "",
          "????????", "\u0663\u0661\u0662", "\uff11\uff10", "0x42c80000", "1,5", "[/b]"]
INTS = ["0n38", "0n-1", "0x1f", "0", "0xa9b40105", "1 ( D3DLIGHT_POINT )", "0n99999999999",
        "0x1ffffffff", "-1", "true", "0y101", "0n", "0x", "1_0", "?", "(null)", ""]
LINES = {  # a field of the first light's dump and the kind of token it takes
    "      +0x05c intensity        : ": FLOATS,
    "      +0x060 falloff          : ": FLOATS,
    "         +0x000 qw               : ": FLOATS,
    "   +0x06c cellID           : ": INTS,
    "   +0x068 d3dLightIndex    : ": INTS,
    "      +0x000 Type             : ": INTS,
}
ALPHABET = "0123456789.+-eE #INDQAFnaif()x ?_\t\u0663"


def read(text: str, bulk: bool, compiled: bool = False) -> str:
    """The capture of `text`: careful (bulk=False), bulk in numpy steps, or bulk compiled."""
    saved = dt_module.COMPILED_AFTER
    dt_module.COMPILED_AFTER = -1 if compiled else 10**15
    try:
        fs = FrameStream(io.BytesIO(text.encode("utf-8")), "<t>", bulk=bulk)
        return capture_of(fs, list(fs)).model_dump_json()
    finally:
        dt_module.COMPILED_AFTER = saved


def compiled_reader() -> bool:
    return dt_module._compiled() is not None


def with_token(key: str, token: str) -> str:
    start = BASE.index("\n" + key) + 1
    end = BASE.index("\n", start)
    return BASE[:start] + key + token + BASE[end:]


def test_every_listed_token_reads_alike_on_every_path():
    assert read(BASE, True) == read(BASE, False)
    for key, tokens in LINES.items():
        for token in tokens + FLOATS + INTS:
            text = with_token(key, token)
            careful = read(text, False)
            assert read(text, True) == careful, (key, token)
            if compiled_reader():
                assert read(text, True, compiled=True) == careful, (key, token)


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(sorted(LINES)), st.text(alphabet=ALPHABET, max_size=14))
def test_any_token_reads_alike_on_every_path(key, token):
    text = with_token(key, token)
    careful = read(text, False)
    assert read(text, True) == careful
    if compiled_reader():
        assert read(text, True, compiled=True) == careful


# decimal texts at the edges of the compiled reader's exact fast path: 2^53, 10^22, digits
# past 19, exponents beyond it, and float32's largest and smallest values
EDGE_FLOATS = ["9007199254740993", "9007199254740992", "9007199254740991e3", "123456789e22",
               "1e22", "1e23", "12345e30", "1e-22", "1e-23", "4.9e-324", "1.17549e-038",
               "1.40130e-045", "3.40282e+038", "3.40283e+038", "0.000588", "00000.5e0001",
               "1234567890123456789012", "0.1234567890123456789012", "-0.0", "+0e-999",
               "5e-400", "1e-45", "7e37", "340282346638528859811704183484516925440"]


FLOAT_TEXTS = st.sampled_from(EDGE_FLOATS) | st.builds(
    lambda v, form: form % v,
    st.floats(width=32, allow_nan=False, allow_infinity=False),
    st.sampled_from(["%g", "%.9g", "%.17g", "%e", "%.3e", "%f"]),
)


@settings(max_examples=300, deadline=None)
@given(FLOAT_TEXTS)
def test_float_texts_at_the_fast_path_edges_read_alike(token):
    if not compiled_reader():
        return
    text = with_token("      +0x05c intensity        : ", token)
    assert read(text, True, compiled=True) == read(text, False)


def test_the_compiled_reader_reads_each_float_as_float_does():
    # the kernel alone: a text in the grammar is read to float()'s bits or left to float(),
    # any other text is refused
    if not compiled_reader():
        return
    import re

    import numpy as np

    from aclight.parse import _scan_numba
    from aclight.parse.values import FLOAT_GRAMMAR

    read_to, left = 0, 0
    for token in EDGE_FLOATS + FLOATS:
        raw = np.frombuffer(token.encode("utf-8"), np.uint8)
        status, value = _scan_numba._float(raw, 0, len(raw), _scan_numba._POW10)
        in_grammar = re.fullmatch(FLOAT_GRAMMAR, token) is not None
        assert (status != 1) == in_grammar, token
        if status == 0:
            assert np.float64(value).tobytes() == np.float64(float(token)).tobytes(), token
            read_to += 1
        left += status == 2
    assert read_to >= 20 and left >= 5  # both outcomes are exercised


SAVED = sorted((FIXTURES.parent).rglob("*.log")) + sorted((FIXTURES.parents[1] / "tests" / "fuzz_cases").glob("*.log"))


def read_file(path, compiled: bool) -> tuple[str, int]:
    saved = dt_module.COMPILED_AFTER
    dt_module.COMPILED_AFTER = -1 if compiled else 10**15
    try:
        with path.open("rb") as handle:
            fs = FrameStream(handle, str(path))
            text = capture_of(fs, list(fs)).model_dump_json()
        return text, fs.parser._bulk.compiled_blocks
    finally:
        dt_module.COMPILED_AFTER = saved


def test_every_saved_capture_reads_alike_compiled_and_in_numpy_steps():
    if not compiled_reader():
        return
    assert len(SAVED) > 30
    compiled_somewhere = 0
    for path in SAVED:
        numpy_text, none = read_file(path, compiled=False)
        compiled_text, blocks = read_file(path, compiled=True)
        assert none == 0
        assert compiled_text == numpy_text, path.name
        compiled_somewhere += blocks
    assert compiled_somewhere > 100  # the switch must matter


# -- ACL1 mem records: the one-step decoder against the record-by-record reader ----------

from conftest import world_records  # noqa: E402

from aclight.parse import stream as stream_module  # noqa: E402

RECORDS = world_records(n_static=3, n_dynamic=1)


def read_records(text: str, monkeypatch, one_step: bool) -> str:
    with monkeypatch.context() as m:
        if not one_step:
            m.setattr(stream_module, "_decode_mem_records", lambda block: None)
        return read(text, True)


def mutate_token(text: str, line_no: int, token_no: int, token: str) -> str:
    lines = text.split("\n")
    mem = [i for i, l in enumerate(lines) if l.startswith("ACL1 mem ")]
    i = mem[line_no % len(mem)]
    parts = lines[i].split(" ")
    k = 3 + token_no % (len(parts) - 3)
    parts[k] = token
    lines[i] = " ".join(parts)
    return "\n".join(lines)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.integers(0, 400), st.integers(0, 64),
       st.text(alphabet="0123456789abcdefABCDEFgG?`x \t\r", min_size=0, max_size=12))
def test_mem_records_read_alike_one_step_and_one_by_one(monkeypatch, line_no, token_no, token):
    text = mutate_token(RECORDS, line_no, token_no, token)
    assert read_records(text, monkeypatch, True) == read_records(text, monkeypatch, False)


def test_crlf_records_read_as_lf_records(monkeypatch):
    crlf = RECORDS.replace("\n", "\r\n")
    assert read_records(crlf, monkeypatch, True) == read_records(RECORDS, monkeypatch, True)


def test_a_long_line_of_non_hex_bytes_cannot_pass_for_a_record(monkeypatch):
    # 256 more non-hex bytes than a record has would wrap an 8-bit count back to the
    # expected one: the line must still be refused, and named
    lines = RECORDS.split("\n")
    i = next(k for k, l in enumerate(lines) if l.startswith("ACL1 mem "))
    n_tokens = len(lines[i].split(" ")) - 2
    bad = "ACL1 mem " + " ".join(["zzzzzzzz"] * n_tokens)
    lines[i] = bad
    text = "\n".join(lines)
    one = read_records(text, monkeypatch, True)
    assert one == read_records(text, monkeypatch, False)
    assert "not-a-number" in one or "bad-record" in one


def many_hits() -> str:
    """Hits enough for several batches, each with something of its own: records dumped
    twice (the later wins), records outside world_lights or running past its end, NaN in
    a light, a count the dumps do not reach, a hit that holds nothing."""
    from conftest import STATIC0, WORLD, mem_records

    end = WORLD + 4 * 3995
    hits = []
    for k in range(300):
        hit = world_records(n_static=1 + k % 3, n_dynamic=k % 2, ambient=0.25 * (k % 4))
        lines = hit.split("\n")
        if k % 7 == 0:  # a light's record printed twice, the second time with other words
            i = next(j for j, l in enumerate(lines) if l.startswith(f"ACL1 mem {STATIC0:08x}"))
            lines.insert(i + 1, lines[i].replace("41200000", "41300000"))
        if k % 11 == 0:
            lines.insert(1, mem_records(WORLD - 0x1000, [1, 2, 3]).strip())  # before the struct
            lines.insert(1, mem_records(end - 8, [5, 6, 7, 8]).strip())  # past its end
        if k % 13 == 0:
            lines.insert(-2, mem_records(STATIC0 + 0x5C, [0x7FC00000]).strip())  # a NaN
        if k % 17 == 0:
            lines.insert(-2, mem_records(WORLD + 0x104, [5]).strip())  # more lights than dumped
        if k % 19 == 0:
            lines = ["ACL1 begin DrawEnvCell", "ACL1 end DrawEnvCell", ""]
        hits.append("\n".join(lines))
    return "".join(hits)


def test_records_of_many_hits_read_alike_one_step_and_one_by_one(monkeypatch):
    # small chunks, so hits straddle them and batches hold the records of several runs
    import aclight.parse as parse_module

    monkeypatch.setattr(parse_module, "CHUNK_BYTES", 1 << 14)
    text = many_hits()
    assert len(text) > 8 * (1 << 14)
    one = read_records(text, monkeypatch, True)
    assert one == read_records(text, monkeypatch, False)
    for code in ("non-finite", "missing-slot"):
        assert code in one
