"""A damaged memory row, record or dump damages its own light only, and says so.

Each case starts from a clean capture, damages one row the way the fuzz campaign found
(a value too many, a dword cut in two by a form feed, a lost dt command line), and checks
that the damage is an error naming the row and its light, that the fields it held are
missing (not shifted into the next field or light), and that every other light is
bit-identical to the clean parse.
"""

import io
import struct

from conftest import FIXTURES, light_words, mem_records

from aclight.parse import FrameStream, capture_of, read_text

DD = (FIXTURES / "dd-rows.log").read_text(encoding="utf-8")
DQ = (FIXTURES / "dq-rows.log").read_text(encoding="utf-8")
DT = (FIXTURES / "dt-renderlight-r2.log").read_text(encoding="utf-8")
RECORDS = (FIXTURES / "printf-records.log").read_text(encoding="utf-8")


def bits(value):
    if isinstance(value, float):
        return struct.pack("<d", value)
    if isinstance(value, (tuple, list)):
        return tuple(bits(v) for v in value)
    if isinstance(value, dict):
        return {k: bits(v) for k, v in value.items()}
    return value


def lights(text):
    capture = read_text(text)
    frame = max(capture.frames, key=lambda f: len(f.lights))
    return capture, {(l.list, l.index): bits(l.model_dump(exclude={"line"})) for l in frame.lights}


def replace_line(text: str, starts: str, new: str) -> str:
    lines = text.split("\n")
    k = next(i for i, l in enumerate(lines) if l.startswith(starts))
    lines[k] = new
    return "\n".join(lines)


def assert_only(text_before: str, text_after: str, damaged: tuple, code: str):
    _, before = lights(text_before)
    capture, after = lights(text_after)
    errors = [d for d in capture.diagnostics if d.code == code]
    assert errors, f"no {code} error: {[d.message for d in capture.diagnostics]}"
    assert any(d.light is not None and (d.light.list, d.light.index) == damaged for d in errors)
    for key, light in before.items():
        if key != damaged:
            assert after.get(key) == light, f"{key} changed"
    return capture, after.get(damaged)


def test_dd_row_with_a_value_too_many_damages_its_light_only():
    row = "00867448  00000000 3f800000 42d90000 43034000"
    assert row in DD
    bad = replace_line(DD, "00867448", "00867448  00000000 3f800000 3f800000 42d90000 43034000")
    capture, light = assert_only(DD, bad, ("static", 0), "bad-row")
    message = next(d.message for d in capture.diagnostics if d.code == "bad-row")
    assert "00867448" in message and "5 values" in message and "4 a row" in message
    # the row held the light's frame origin x, y (+0x98..+0xA4): missing, never shifted
    damaged = [d for d in capture.diagnostics if d.code == "damaged"]
    assert damaged and "m_fOrigin" in damaged[0].message
    assert light is None or light["position"] is None


def test_dd_row_cut_by_a_form_feed_does_not_spill_into_the_next_light():
    lines = DD.split("\n")
    k = next(i for i, l in enumerate(lines) if l.startswith("00867468"))
    address, *words = lines[k].split()
    words[1] = words[1][:4] + "\f" + words[1][4:]
    bad = replace_line(DD, "00867468", f"{address}  {' '.join(words)}")
    assert_only(DD, bad, ("static", 0), "bad-row")


def test_dq_row_with_a_value_too_many_damages_its_light_only():
    lines = DQ.split("\n")
    k = next(i for i, l in enumerate(lines) if l.startswith("00000000`008673a8") or l.startswith("008673a8"))
    address, *words = lines[k].split()
    bad = replace_line(DQ, address, f"{address}  {words[0]} 12345678`9abcdef0 {' '.join(words[1:])}")
    assert_only(DQ, bad, ("static", 0), "bad-row")


def test_mem_record_with_a_dword_too_many_does_not_write_into_the_next_slot():
    lines = RECORDS.split("\n")
    k = next(i for i, l in enumerate(lines) if l.startswith("ACL1 mem 008673a8"))
    parts = lines[k].split(" ")
    parts.insert(10, "3f800000")
    bad = replace_line(RECORDS, "ACL1 mem 008673a8", " ".join(parts))
    capture, _ = assert_only(RECORDS, bad, ("static", 0), "bad-record")
    assert any("runs 4 bytes into the next slot" in d.message for d in capture.diagnostics)


def test_mem_record_with_a_dword_cut_in_two_keeps_the_fields_before_the_cut():
    lines = RECORDS.split("\n")
    k = next(i for i, l in enumerate(lines) if l.startswith("ACL1 mem 008673a8"))
    parts = lines[k].split(" ")
    cut = 3 + 0x78 // 4  # the light frame's qx (+0x78)
    parts[cut] = parts[cut][:4] + "\f" + parts[cut][4:]
    bad = replace_line(RECORDS, "ACL1 mem 008673a8", " ".join(parts))
    _, before = lights(RECORDS)
    capture, after = lights(bad)
    assert any(d.code == "bad-record" and "not eight hex digits" in d.message for d in capture.diagnostics)
    for key, light in before.items():
        if key != ("static", 0):
            assert after.get(key) == light
    # what the record held before the cut (the light's type, its cell) is still there
    light = after.get(("static", 0))
    assert light is not None and light["type"] == before[("static", 0)]["type"]
    assert light["cell_id"] == before[("static", 0)]["cell_id"]


def test_a_lost_dt_command_line_never_lets_the_next_dump_overwrite_the_light_before():
    lines = DT.split("\n")
    echoes = [i for i, l in enumerate(lines) if "acclient!RenderLight" in l]
    assert len(echoes) >= 2
    del lines[echoes[1]]
    bad = "\n".join(lines)
    _, before = lights(DT)
    capture, after = lights(bad)
    assert after[("static", 0)] == before[("static", 0)]
    assert any(d.code == "no-address" and "no dt command before it" in d.message for d in capture.diagnostics)
    assert ("static", 1) not in after  # its dump has no address: said, never guessed


def test_two_dt_commands_on_one_line_read_both_lights():
    lines = DT.split("\n")
    echoes = [i for i, l in enumerate(lines) if "acclient!RenderLight" in l]
    first, second = lines[echoes[0]], lines[echoes[1]]
    command = second.split("> ", 1)[1]
    lines[echoes[0]] = f"{first}; {command}"
    del lines[echoes[1]]
    _, before = lights(DT)
    capture, after = lights("\n".join(lines))
    assert after[("static", 0)] == before[("static", 0)]
    assert after[("static", 1)] == before[("static", 1)]


def test_script_warnings_are_diagnostics():
    text = RECORDS.replace("ACL1 end", "aclight-warning num_static_lights 0000007b read, 60 dumped\nACL1 end", 1)
    capture = read_text(text)
    found = [d for d in capture.diagnostics if d.code == "script-warning"]
    assert found and found[0].severity == "warning"
    assert found[0].message == "num_static_lights 0000007b read, 60 dumped"


def test_a_dump_cut_short_at_the_end_of_the_log_is_read_without_a_crash():
    # a block of a known shape whose last line is shorter than that line's key, at the
    # very end of the text: the bulk reader's key check read past the end of its buffer
    lines = DT.split("\n")
    first = next(i for i, l in enumerate(lines) if "acclient!RenderLight" in l)
    dump = lines[first : first + 12]
    cut = dump[:-1] + [dump[-1][:9]]
    text = "\n".join(dump + cut) + "\n"
    fast = FrameStream(io.BytesIO(text.encode()), "<t>")
    slow = FrameStream(io.BytesIO(text.encode()), "<t>", bulk=False)
    assert capture_of(fast, list(fast)) == capture_of(slow, list(slow))


def test_a_value_split_in_the_last_row_of_a_dump_does_not_land_on_the_next_light():
    # dd 008673a8 L37 ends in a row of three dwords: a form feed splitting one of them
    # makes four, which a row may hold, but the fourth lies past what the command asked
    # for: the next light's D3DLIGHT9 Type
    lines = DD.split("\n")
    k = next(i for i, l in enumerate(lines) if l.startswith("00867478"))
    address, *words = lines[k].split()
    assert len(words) == 3
    words[0] = words[0][:4] + "\f" + words[0][4:]
    bad = replace_line(DD, "00867478", f"{address}  {' '.join(words)}")
    capture, _ = assert_only(DD, bad, ("static", 0), "bad-row")
    assert any("running past 00867484" in d.message for d in capture.diagnostics)


def test_a_bad_word_a_later_dump_overrides_is_still_said():
    # an em dash in a dd word is no number; a dt dump of the same light later in the hit
    # gives the word's value, which is used, and the bad word must not go unsaid
    lines = DT.split("\n")
    k = next(i for i, l in enumerate(lines) if "acclient!RenderLight 0x008673a8" in l)
    lines[k:k] = ["0:000> dd 008673a8 L4", "008673a8  00000000 3f80\u2014000 00000000 00000000"]
    _, before = lights(DT)
    capture, after = lights("\n".join(lines))
    said = [d for d in capture.diagnostics if d.code == "damaged-dump"]
    assert len(said) == 1 and said[0].severity == "warning"
    assert said[0].light is not None and (said[0].light.list, said[0].light.index) == ("static", 0)
    assert "light.Diffuse.r" in said[0].message and "not a number" in said[0].message
    assert after == before  # the later dump's values, every light as in the clean capture


def test_a_bracketed_hit_with_nothing_readable_keeps_the_later_frames_numbers():
    # three hits, each ACL1 begin ... ACL1 end; the middle one loses its only record: it
    # stays a (lightless) frame, so the third is still frame 2 with the same lights
    hit = "ACL1 begin config_hardware_light\n" + mem_records(0x0086A84C, light_words()) + "ACL1 end config_hardware_light\n"
    broken = hit + "ACL1 begin config_hardware_light\nACL1 end config_hardware_light\n" + hit
    clean = read_text(hit * 3)
    capture = read_text(broken)
    assert [f.index for f in capture.frames] == [0, 1, 2]
    assert capture.frames[1].lights == []
    same = [l.model_dump(exclude={"line"}) for l in capture.frames[2].lights]
    assert same == [l.model_dump(exclude={"line"}) for l in clean.frames[2].lights]
