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
        for token in tokens + FLOATS + INTS:
            text = with_token(key, token)
            assert read(text, True) == read(text, False), (key, token)


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(sorted(LINES)), st.text(alphabet=ALPHABET, max_size=14))
def test_any_token_reads_alike_on_both_paths(key, token):
    text = with_token(key, token)
    assert read(text, True) == read(text, False)


def test_the_bulk_path_is_the_one_taken_on_plain_dumps():
    # the switch must matter: on a clean dump the bulk reader takes every block
    fs = FrameStream(io.BytesIO(BASE.encode()), "<t>")
    list(fs)
    assert fs.parser._bulk.shapes, "no block shape was learnt: the bulk path never ran"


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
