"""`parse --json` written while reading: the same document the models give, valid against
the committed schema, whatever the capture."""

import io
import json

import jsonschema
import numpy as np
import pytest
from conftest import FIXTURES, ROOT, world_records
from typer.testing import CliRunner

from aclight.cli import app
from aclight.parse import FrameStream, read_capture, read_text, write_json

CAPTURES = sorted(FIXTURES.glob("*.log")) + [ROOT / "aclight" / "data" / "holtburg-meeting-hall.log"]
SCHEMA = json.loads((ROOT / "schemas" / "capture.schema.json").read_text(encoding="utf-8"))
PARSE_SCHEMA = json.loads((ROOT / "schemas" / "parse.schema.json").read_text(encoding="utf-8"))


def streamed(data: bytes, source: str = "<text>", frame=None) -> str:
    out = io.StringIO()
    write_json(FrameStream(io.BytesIO(data), source), out, frame)
    return out.getvalue()


@pytest.mark.parametrize("path", CAPTURES, ids=lambda p: p.name)
def test_streamed_document_equals_the_models_and_validates(path):
    text = streamed(path.read_bytes(), str(path))
    doc = json.loads(text)
    jsonschema.validate(doc, SCHEMA)
    jsonschema.validate(doc, PARSE_SCHEMA)
    assert doc == json.loads(read_capture(path).model_dump_json())


def test_a_light_repeated_across_hits_keeps_its_own_line():
    # the same two lights dumped in three hits: their JSON is formatted once, reused with
    # each dump's own line number
    hit = world_records(n_static=2)
    doc = json.loads(streamed((hit * 3).encode()))
    lines = [[light["line"] for light in f["lights"]] for f in doc["frames"]]
    assert len(lines) == 3
    per_hit = hit.count("\n")
    assert lines[1] == [n + per_hit for n in lines[0]]
    assert lines[2] == [n + 2 * per_hit for n in lines[0]]
    first, second = doc["frames"][0]["lights"], doc["frames"][1]["lights"]
    assert [dict(l, line=0) for l in first] == [dict(l, line=0) for l in second]


def test_two_lights_differing_in_one_word_are_not_confused():
    # same slot, one bit apart in the intensity: a cache keyed on less than every word
    # would print the first light's JSON for the second
    a = world_records(n_static=1)
    b = a.replace("42c80000", "42c80001", 1)
    assert a != b
    doc = json.loads(streamed((a + b).encode()))
    i0, i1 = (f["lights"][0]["intensity"] for f in doc["frames"])
    assert i0 == 100.0 and i1 == pytest.approx(100.00000762939453, abs=0) and i0 != i1


def test_non_finite_header_values_are_written_as_strings():
    text = "\n".join([
        "0:000> dt acclient!LightParms 008672a0",
        "   +0x000 ambient_color    : RGBColor",
        "      +0x000 r                : 1.#QNAN",
        "      +0x004 g                : 0.2",
        "      +0x008 b                : inf",
        "",
    ])
    doc = json.loads(streamed(text.encode()))
    jsonschema.validate(doc, SCHEMA)
    assert doc == json.loads(read_text(text).model_dump_json())


def test_frame_option_keeps_one_frame_and_an_absent_one_is_a_usage_error():
    runner = CliRunner()
    hall = str(ROOT / "aclight" / "data" / "holtburg-meeting-hall.log")
    full = json.loads(runner.invoke(app, ["parse", "--json", hall]).stdout)
    assert len(full["frames"]) > 1
    one = runner.invoke(app, ["parse", "--json", "--frame", "1", hall])
    assert one.exit_code == 0
    doc = json.loads(one.stdout)
    assert [f["index"] for f in doc["frames"]] == [1]
    assert doc["frames"][0] == full["frames"][1]
    missing = runner.invoke(app, ["parse", "--json", "--frame", "99", hall])
    assert missing.exit_code == 2
    assert "no frame 99" in missing.stderr


def test_several_files_are_one_document_of_captures():
    runner = CliRunner()
    paths = [str(FIXTURES / "dd-rows.log"), str(FIXTURES / "df-rows.log")]
    doc = json.loads(runner.invoke(app, ["parse", "--json", *paths]).stdout)
    jsonschema.validate(doc, PARSE_SCHEMA)
    assert [c["source"] for c in doc["captures"]] == paths
    for c in doc["captures"]:
        jsonschema.validate(c, SCHEMA)


def test_lights_whose_hashes_collide_still_get_their_own_text(monkeypatch):
    # every row hashes alike when the weights are zero: only the full comparison of the
    # rows can keep two lights apart
    from aclight.parse import image

    data = (world_records(n_static=3, n_dynamic=1) * 2).encode()
    honest = streamed(data)
    monkeypatch.setattr(image, "ROW_WEIGHTS", np.zeros(256, np.uint64))
    assert streamed(data) == honest


def test_past_the_diagnostic_limit_the_rest_are_counted_not_kept(monkeypatch):
    # a log of garbage must not keep a diagnostic per line in memory: past the limit they
    # are counted by kind and named once at the end, and --strict still sees them
    from aclight.parse import stream

    monkeypatch.setattr(stream, "MAX_DIAGNOSTICS", 5)
    text = "".join(f"ACL1 zork {k}\n" for k in range(12))
    capture = read_text(text)
    listed = [d for d in capture.diagnostics if d.code == "bad-record"]
    assert len(listed) == 6  # five kept, then one that counts the other seven
    summary = listed[-1]
    assert summary.line is None and summary.severity == "error"
    assert summary.message.startswith("7 more bad-record errors not listed")


def test_a_negative_frame_counts_from_the_end_in_the_json_too():
    runner = CliRunner()
    hall = str(ROOT / "aclight" / "data" / "holtburg-meeting-hall.log")
    full = json.loads(runner.invoke(app, ["parse", "--json", hall]).stdout)["frames"]
    for k in (-1, -2, -len(full)):
        doc = json.loads(runner.invoke(app, ["parse", "--json", "--frame", str(k), hall]).stdout)
        assert doc["frames"] == [full[k]]
    assert runner.invoke(app, ["parse", "--json", "--frame", str(-len(full) - 1), hall]).exit_code == 2


def test_headers_apart_only_in_the_sign_of_a_zero_are_not_confused():
    # 0.0 == -0.0, yet they print apart: a header remembered by value would print one
    # frame's ambient colour for the other
    a, b = world_records(ambient=0.0), world_records(ambient=-0.0)
    assert a != b
    data = (a + b + a).encode()
    text = streamed(data)
    ambient = [f["ambient_color"] for f in json.loads(text)["frames"]]
    assert [[str(x) for x in c] for c in ambient] == [["0.0"] * 3, ["-0.0"] * 3, ["0.0"] * 3]
    assert json.loads(text) == json.loads(read_text(data).model_dump_json())


def test_many_hits_stream_as_the_models_say(monkeypatch):
    # hits across several chunks and batches, some with a light of a problem (the
    # careful path) among plain ones: the streamed lights keep the models' order
    import aclight.parse as parse_module
    from test_one_grammar import many_hits

    monkeypatch.setattr(parse_module, "CHUNK_BYTES", 1 << 14)
    data = many_hits().encode()
    doc = json.loads(streamed(data))
    jsonschema.validate(doc, SCHEMA)
    assert doc == json.loads(read_text(data).model_dump_json())
    assert len(doc["frames"]) > 2 * 128


def test_a_full_text_cache_keeps_what_the_batch_still_needs(monkeypatch):
    # hits whose lights are mostly those of the hit before, one light new in each: when the
    # cache overflows in a batch that holds both, the texts it already had must survive
    # the fresh start (they were dropped, and the batch's lookup of them failed)
    from aclight.parse import jsonout

    hits = []
    for k in range(40):
        hit = world_records(n_static=4)
        hits.append(hit.replace("42c80000", f"{0x42c80000 + k:08x}", 1))  # one light's intensity
    data = "".join(hits).encode()
    honest = json.loads(streamed(data))
    monkeypatch.setattr(jsonout, "_TEMPLATE_CACHE", 6)
    monkeypatch.setattr(jsonout, "_WRITE_BATCH", 5)
    assert json.loads(streamed(data)) == honest
    assert honest == json.loads(read_text(data).model_dump_json())
    # and the formats of whole runs of lights, dropped at every turn, are made again right
    monkeypatch.setattr(jsonout, "_FORM_CHARS", 0)
    assert json.loads(streamed(data)) == honest


def test_a_dynamic_light_with_a_static_lights_words_keeps_its_list():
    # the same words in static slot 0 and dynamic slot 0: one text was made for both, and
    # the dynamic light was written as the static one
    from conftest import DYNAMIC0, STATIC0, WORLD, light_words, mem_records

    words = light_words(pos=(10.0, 20.0, 2.0))
    hit = "".join([
        "ACL1 begin DrawEnvCell\n",
        mem_records(WORLD, [0x3E4CCCCD] * 3 + [0] * 7),
        mem_records(WORLD + 0x104, [1]),
        mem_records(WORLD + 0x35A8, [1]),
        mem_records(STATIC0, words),
        mem_records(DYNAMIC0, words),
        "ACL1 end DrawEnvCell\n",
    ])
    data = (hit * 3).encode()
    doc = json.loads(streamed(data))
    assert [(l["list"], l["index"]) for l in doc["frames"][0]["lights"]] == [("static", 0), ("dynamic", 0)]
    assert doc == json.loads(read_text(data).model_dump_json())
