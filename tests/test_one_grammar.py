"""The dt bulk reader and the careful, line-by-line reader agree on every token: the same
value or the same diagnostic, and nothing else in the capture changes."""

import io

from conftest import FIXTURES
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from aclight.parse import FrameStream, capture_of

BASE = (FIXTURES / "dt-renderlight-r2.log").read_text(encoding="utf-8")

# token classes a float or int field may carry, as cdb and damage print them
FLOATS = ["100", "0.588", "-4.31602e+008", "6.36908e-022", "1e5", ".5", "5.", "+1.5", "-0",
          "1.#QNAN0", "-1.#IND00", "1.#J", "nan", "-nan(ind)", "inf", "1e999", "3.4028236e38",
          "3.40282e+038", "1_00", " 1.5", "1.5 ", "1.5\t", "1.2.3", "1e", "e5", "--1", "",
          "????????", "\u0663\u0661\u0662", "\uff11\uff10", "0x42c80000", "1,5", "[/b]"]
INTS = ["0n38", "0n-1", "0x1f", "0", "0xa9b40105", "1 ( D3DLIGHT_POINT )", "0n99999999999",
        "0x1ffffffff", "-1", "true", "0y101", "0n", "0x", "1_0", "?", "(null)", ""]
# decimal texts at the edges of exact decimal reading (2^53, 10^22, digits past 19, far
# exponents), zeros in every spelling, and float32's largest and smallest values
EDGE_FLOATS = ["9007199254740993", "9007199254740992", "9007199254740991e3", "123456789e22",
               "1e22", "1e23", "12345e30", "1e-22", "1e-23", "4.9e-324", "1.17549e-038",
               "1.40130e-045", "3.40282e+038", "3.40283e+038", "0.000588", "00000.5e0001",
               "1234567890123456789012", "0.1234567890123456789012", "-0.0", "+0e-999",
               "5e-400", "1e-45", "7e37", "340282346638528859811704183484516925440"]

LINES = {  # a field of the first light's dump and the kind of token it takes
    "      +0x05c intensity        : ": FLOATS,
    "      +0x060 falloff          : ": FLOATS,
    "         +0x000 qw               : ": FLOATS,
    "   +0x06c cellID           : ": INTS,
    "   +0x068 d3dLightIndex    : ": INTS,
    "      +0x000 Type             : ": INTS,
}
ALPHABET = "0123456789.+-eE #INDQAFnaif()x ?_\t\u0663"


def read(text: str, bulk: bool) -> str:
    fs = FrameStream(io.BytesIO(text.encode("utf-8")), "<t>", bulk=bulk)
    return capture_of(fs, list(fs)).model_dump_json()


def with_token(key: str, token: str) -> str:
    start = BASE.index("\n" + key) + 1
    end = BASE.index("\n", start)
    return BASE[:start] + key + token + BASE[end:]


def test_every_listed_token_reads_alike_on_both_paths():
    assert read(BASE, True) == read(BASE, False)
    for key, tokens in LINES.items():
        for token in tokens + FLOATS + INTS + EDGE_FLOATS:
            text = with_token(key, token)
            assert read(text, True) == read(text, False), (key, token)


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(sorted(LINES)), st.text(alphabet=ALPHABET, max_size=14))
def test_any_token_reads_alike_on_both_paths(key, token):
    text = with_token(key, token)
    assert read(text, True) == read(text, False)


FLOAT_TEXTS = st.sampled_from(EDGE_FLOATS) | st.builds(
    lambda v, form: form % v,
    st.floats(width=32, allow_nan=False, allow_infinity=False),
    st.sampled_from(["%g", "%.9g", "%.17g", "%e", "%.3e", "%f"]),
)


@settings(max_examples=300, deadline=None)
@given(FLOAT_TEXTS)
def test_float_texts_in_every_printf_form_read_alike(token):
    text = with_token("      +0x05c intensity        : ", token)
    assert read(text, True) == read(text, False)


SAVED = sorted((FIXTURES.parent).rglob("*.log")) + sorted((FIXTURES.parents[1] / "tests" / "fuzz_cases").glob("*.log"))


def read_file(path, bulk: bool) -> tuple[str, int]:
    with path.open("rb") as handle:
        fs = FrameStream(handle, str(path), bulk=bulk)
        text = capture_of(fs, list(fs)).model_dump_json()
    return text, len(fs.parser._bulk.shapes)


def test_every_saved_capture_reads_alike_in_bulk_and_line_by_line():
    assert len(SAVED) > 30
    learnt = 0
    for path in SAVED:
        careful, none = read_file(path, bulk=False)
        bulk, shapes = read_file(path, bulk=True)
        assert none == 0
        assert bulk == careful, path.name
        learnt += shapes
    assert learnt > 10  # the bulk path ran


# -- ACL1 mem records: the one-step decoder against the record-by-record reader ----------

from conftest import world_records  # noqa: E402

from aclight.parse import stream as stream_module  # noqa: E402

RECORDS = world_records(n_static=3, n_dynamic=1)


def read_records(text: str, monkeypatch, one_step: bool) -> str:
    with monkeypatch.context() as m:
        if not one_step:
            m.setattr(stream_module, "_decode_mem_records", lambda *args: None)
        return read(text, True)


def mutate_token(text: str, line_no: int, token_no: int, token: str,
                 kinds: tuple[str, ...] = ("ACL1 mem ",), first: int = 3) -> str:
    """`text` with one token of one record (of the kinds given) replaced: the `line_no`th
    such record, its `token_no`th token from `first` on (both taken modulo what there is)."""
    lines = text.split("\n")
    records = [i for i, l in enumerate(lines) if l.startswith(kinds)]
    i = records[line_no % len(records)]
    parts = lines[i].split(" ")
    k = first + token_no % (len(parts) - first)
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


# -- the chunk cut into pieces: numpy steps against the pattern -----------------------

from aclight.parse.dt import BulkReader  # noqa: E402

PIECE_LINES = ["   +0x000 x : 1", "\t+0x004 y : 2", "+0x008 z : 3", "ACL1 mem 008672a0 00000000",
               "ACL1 begin DrawEnvCell", "ACL1 end DrawEnvCell", "ACL1 begin", "ACL1 beginX y",
               "ACL1 endx", "ACL1 mem", "ACL1  mem 1", "0:000> dt acclient!RenderLight 008673a8",
               "", " ", "\r", "quit:", "Breakpoint 0 hit", "ACL1 me", "AC", "x\ry", " \r ", "ACL1 end "]


@settings(max_examples=400, deadline=None)
@given(st.lists(st.sampled_from(PIECE_LINES) | st.text(alphabet="AC1L memgindx+ \t\r0:", max_size=12),
                max_size=30),
       st.sampled_from(["\n", "\r\n"]))
def test_pieces_cut_in_numpy_steps_are_the_patterns_pieces(lines, end):
    text = "".join(line + end for line in lines)
    reader = BulkReader()
    reader.begin(text)
    got = reader.pieces()
    if not text:
        assert got is None
        return
    assert got == stream_module._pattern_pieces(text)


# -- ACL1 vtx and tri records: one step against record by record ------------------------

HALL_TEXT = (FIXTURES.parents[1] / "aclight" / "data" / "holtburg-meeting-hall.log").read_bytes().decode("cp1252")


def mutate_geometry(text: str, line_no: int, token_no: int, token: str) -> str:
    return mutate_token(text, line_no, token_no, token, ("ACL1 vtx ", "ACL1 tri "), first=2)


def test_the_halls_geometry_is_read_in_runs():
    fs = FrameStream(io.BytesIO(HALL_TEXT.encode("cp1252")), "<t>")
    calls = []
    real = fs.parser._put_geometry
    fs.parser._put_geometry = lambda *a: calls.append(len(a[0]) + len(a[1])) or real(*a)
    capture = capture_of(fs, list(fs))
    assert sum(calls) == HALL_TEXT.count("ACL1 vtx ") + HALL_TEXT.count("ACL1 tri ")
    assert capture.model_dump_json() == read(HALL_TEXT, False)


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 400), st.integers(0, 10),
       st.sampled_from(["00000000", "0000000", "000000000", "0000000g", "????????", "ffffffff",
                        "00000400", "a9b40101", "00000001", "", "0000 000", "7fc00000"])
       | st.text(alphabet="0123456789abcdefABCDEFg? \t\r", min_size=0, max_size=10))
def test_geometry_records_read_alike_in_runs_and_one_by_one(line_no, token_no, token):
    text = mutate_geometry(HALL_TEXT, line_no, token_no, token)
    assert read(text, True) == read(text, False)


def test_a_geometry_record_repeated_in_a_run_keeps_the_later_one():
    lines = HALL_TEXT.split("\n")
    i = next(k for k, l in enumerate(lines) if l.startswith("ACL1 vtx "))
    again = lines[i].split(" ")
    again[-2] = "3f000000"  # the same vertex, another normal z
    lines.insert(i + 1, " ".join(again))
    text = "\n".join(lines)
    assert read(text, True) == read(text, False)
    assert read(text, True) != read(HALL_TEXT, True)


# -- many texts at once: each distinct text parsed once ---------------------------------

def many_dumps(tokens: list[str], key: str = "      +0x05c intensity        : ") -> str:
    """The fixture's hit again and again, each copy's field `key` another token."""
    return "".join(with_token(key, t) for t in tokens)


MANY = [t for t in FLOATS + EDGE_FLOATS] * 12
MANY_INTS = INTS * 24


def test_many_dumps_of_every_token_read_alike_on_both_paths():
    for text in (many_dumps(MANY), many_dumps(MANY_INTS, "   +0x06c cellID           : "),
                 many_dumps(MANY_INTS, "      +0x000 Type             : ")):
        assert read(text, True) == read(text, False)


def test_texts_that_share_a_hash_are_still_told_apart(monkeypatch):
    # with every multiplier zero every text hashes alike and lands in one group: the full
    # comparison must split them again
    import numpy as np

    from aclight.parse import image

    texts = [many_dumps(MANY), many_dumps(MANY_INTS, "   +0x06c cellID           : ")]
    careful = [read(t, False) for t in texts]
    monkeypatch.setattr(image, "ROW_WEIGHTS", np.zeros(256, np.uint64))
    assert [read(t, True) for t in texts] == careful


def test_grouped_texts_read_as_each_alone():
    import numpy as np

    from aclight.parse.dt import BulkReader

    texts = [t for t in FLOATS + EDGE_FLOATS if t.isascii() and "\t" not in t and " " not in t and t]
    texts = texts * 30
    chunk = " ".join(texts) + "\n"
    reader = BulkReader()
    reader.begin(chunk)
    reader._prepare()
    starts = np.cumsum([0] + [len(t) + 1 for t in texts[:-1]])
    ends = starts + np.array([len(t) for t in texts])
    grouped = reader._parse_texts(starts, ends)
    alone = np.array([reader._parse_run(np.array([s]), np.array([e]))[0] for s, e in zip(starts, ends)])
    assert len(texts) >= 256
    assert grouped.tobytes() == alone.tobytes()


def test_a_signalling_nan_in_a_vertex_is_said_without_a_python_warning():
    import warnings

    lines = HALL_TEXT.split("\n")
    i = next(k for k, l in enumerate(lines) if l.startswith("ACL1 vtx "))
    parts = lines[i].split(" ")
    parts[4] = "7f800001"  # x: a signalling NaN
    lines[i] = " ".join(parts)
    text = "\n".join(lines)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fast, slow = read(text, True), read(text, False)
    assert fast == slow and '"non-finite"' in fast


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
