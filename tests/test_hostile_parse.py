"""Hostile input found by a fuzz campaign: each case a few lines written here, named after
the case that found it. The parser must neither raise nor hang, must say what is wrong on
its line, and must quote at most a short stretch of what it complains of.

Inputs for the regex cases are sized so the fixed parser takes milliseconds and the old
one many seconds (its patterns backtracked quadratically): a regression shows as a test
that does not finish, so no wall-clock time is asserted.
"""

from __future__ import annotations

import re

import pytest

from aclight.parse import CaptureParser, read_text
from aclight.parse.dt import FIELD
from aclight.parse.expr import evaluate
from aclight.parse.stream import _ROW, MAX_LINE_CHARS
from aclight.parse.values import parse_address, parse_float, parse_int
from aclight.scene import SCENE_NESTING_MAX, SceneError, load_scene, parse_scene
from aclight.schemas import Capture

DT_LIGHT = """\
   +0x000 light            : _D3DLIGHT9
      +0x000 Type             : 0 ( )
   +0x068 d3dLightIndex    : {index}
   +0x06c cellID           : {cell}
   +0x070 info             : LIGHTINFO
      +0x000 type             : 0n0
      +0x004 offset           : Frame
         +0x000 qw               : 1
         +0x004 qx               : 0
         +0x008 qy               : 0
         +0x00c qz               : 0
         +0x034 m_fOrigin        : AC1Legacy::Vector3
            +0x000 x                : 101.5
            +0x004 y                : 55.25
            +0x008 z                : 2.2
      +0x050 color            : RGBColor
         +0x000 r                : 1
         +0x004 g                : 0.588
         +0x008 b                : 0.314
      +0x05c intensity        : {intensity}
      +0x060 falloff          : 4
      +0x064 cone_angle       : 6.36908e-022
   +0x0d8 distancesq       : 12.5
"""
HEAD = "0:000> dd 008673a4 L1\n008673a4  00000001\n0:000> dt acclient!RenderLight 0x008673a8 -r3\n"
NOISE = "ModLoad: 6f2e0000 6f35a000   C:\\Windows\\SysWOW64\\d3d9.dll\n"
FIELD_LINE = {"index": 6, "cell": 7, "intensity": 23}  # the line each placeholder lands on


def dt_capture(careful: bool = False, **values: str) -> str:
    """One static light dumped by `dt`. ``careful``: a noise line after the dump's first
    line, so the rest goes through the line-by-line path instead of the block one."""
    fields = {"index": "0n-1", "cell": "0xa9b40105", "intensity": "100"} | values
    body = DT_LIGHT.format(**fields)
    if careful:
        first, rest = body.split("\n", 1)
        body = first + "\n" + NOISE + rest
    return HEAD + body


def line_of(field: str, careful: bool) -> int:
    return FIELD_LINE[field] + careful


def well_formed(cap: Capture) -> Capture:
    for d in cap.diagnostics:
        assert len(d.message.splitlines()) == 1 and len(d.message) < 300, d
    Capture.model_validate_json(cap.model_dump_json())
    return cap


def parse(text: str) -> Capture:
    return well_formed(read_text(text))


def only_light(cap: Capture):
    (frame,) = cap.frames
    (light,) = frame.lights
    return light


def keeps_the_rest(light) -> None:
    assert light.position == (101.5, 55.25, 2.2)
    assert light.color == (1.0, 0.588, 0.314)


BOTH_PATHS = pytest.mark.parametrize("careful", [False, True], ids=["block", "line-by-line"])


# -- case 1: a 300-hex-digit value ------------------------------------------------------


@BOTH_PATHS
def test_case1_300_hex_digit_value_is_out_of_range_not_an_overflow(careful):
    cap = parse(dt_capture(careful, cell="0x" + "f" * 300))
    light = only_light(cap)
    assert light.cell_id is None and light.intensity == 100.0
    keeps_the_rest(light)
    (diag,) = cap.diagnostics
    assert diag.code == "out-of-range" and diag.severity == "error"
    assert diag.line == line_of("cell", careful) and diag.light.index == 0
    assert "cellID '0xffffffffffffffffffffffffffffffffffffff'... (302 characters)" in diag.message
    assert "u32 holds 0 to 4294967295" in diag.message


# -- case 2: a 5000-digit integer -------------------------------------------------------


def test_case2_5000_digit_integer_is_read_whole_past_ints_digit_limit():
    assert parse_int("1" + "0" * 5000) == 10**5000
    assert parse_int("0n-1" + "0" * 5000) == -(10**5000)
    assert parse_int("0n" + "9" * 5000 + " ( D3DLIGHT_POINT )") == 10**5000 - 1


@BOTH_PATHS
def test_case2_5000_digit_integer_in_a_dump_is_out_of_range(careful):
    cap = parse(dt_capture(careful, index="0n" + "9" * 5000))
    light = only_light(cap)
    assert light.d3d_light_index is None and light.cell_id == 0xA9B40105
    keeps_the_rest(light)
    (diag,) = cap.diagnostics
    assert diag.code == "out-of-range" and diag.line == line_of("index", careful)
    assert "d3dLightIndex '0n99999999" in diag.message and "(5,002 characters)" in diag.message


# -- case 3: a value of two spaces ------------------------------------------------------


def test_case3_value_of_two_spaces_is_not_an_int():
    assert parse_int("  ") is None
    assert parse_int("\t") is None


@BOTH_PATHS
def test_case3_value_of_two_spaces_in_an_int_field_is_not_a_number(careful):
    # "d3dLightIndex    :   ": the block path reads "  " after ": " (it was an IndexError)
    cap = parse(dt_capture(careful, index="  "))
    light = only_light(cap)
    assert light.d3d_light_index is None
    keeps_the_rest(light)
    (diag,) = cap.diagnostics
    assert diag.code == "not-a-number" and diag.line == line_of("index", careful)
    assert diag.message == "static light 0: d3dLightIndex: not a number"


# -- case 4: deeply nested scene TOML ---------------------------------------------------

SCENE = "version = 1\n[[cells]]\ncell_id = 1\n{extra}[[cells.boxes]]\nmin = [0, 0, 0]\nmax = [1, 1, 1]\n"


def scene_error(text: str, source: str = "deep.toml") -> str:
    with pytest.raises(SceneError) as caught:
        parse_scene(text, source)
    message = str(caught.value)
    assert len(message.splitlines()) == 1 and len(message) < 200, message
    return message


TOO_DEEP = f"nesting deeper than {SCENE_NESTING_MAX} levels"


def test_case4_400_nested_arrays_are_one_line_naming_file_and_line():
    text = SCENE.format(extra="origin = " + "[" * 400 + "]" * 400 + "\n")
    assert scene_error(text).startswith(f"deep.toml:4: {TOO_DEEP}")


def test_case4_1000_level_dotted_tables_are_one_line_naming_file_and_line():
    header = SCENE.format(extra="") + "[" + ".".join(["a"] * 1000) + "]\nx = 1\n"
    assert scene_error(header).startswith(f"deep.toml:7: {TOO_DEEP}")
    key = SCENE.format(extra=".".join(["a"] * 1000) + " = 1\n")
    assert scene_error(key).startswith(f"deep.toml:4: {TOO_DEEP}")


@pytest.mark.parametrize(
    "value",
    ["[" * 3000 + "]" * 3000, "{a = " * 3000 + "1" + "}" * 3000, "[{a = [" * 1000 + "]}]" * 1000],
    ids=["arrays", "inline-tables", "both"],
)
def test_case4_3000_levels_never_reach_tomllibs_recursion(value):
    text = SCENE.format(extra="origin = " + value + "\n")
    assert scene_error(text).startswith(f"deep.toml:4: {TOO_DEEP}")


def test_case4_brackets_inside_strings_and_comments_are_not_nesting():
    deep = "[" * 100
    extra = (
        f'description = "{deep}"  # {deep}\n'
        f"name = '{deep}'\n"
        f'notes = """\n{deep}\n"""\n'
    )
    message = scene_error(SCENE.format(extra=extra))  # valid TOML, but not a valid scene
    assert TOO_DEEP not in message and "unknown key" in message


def test_case4_at_the_limit_is_a_scene_error_about_the_value_not_nesting():
    depth = SCENE_NESTING_MAX - 3  # [[cells]] and origin = [...] are levels of their own
    text = SCENE.format(extra="origin = " + "[" * depth + "]" * depth + "\n")
    message = scene_error(text)
    assert TOO_DEEP not in message and "origin: must be [x, y, z]" in message


def test_case4_deep_scene_file_names_the_file(tmp_path):
    path = tmp_path / "deep.toml"
    path.write_text(SCENE.format(extra="origin = " + "[" * 3000 + "]" * 3000 + "\n"))
    with pytest.raises(SceneError, match=re.escape(f"{path}:4: {TOO_DEEP}")):
        load_scene(path)


def test_case4_integer_of_5000_digits_is_a_scene_error_not_a_valueerror():
    message = scene_error(SCENE.format(extra="origin = [" + "9" * 5000 + ", 0, 0]\n"))
    assert message.startswith("deep.toml:4: not valid TOML: an integer of more than 4300")
    message = scene_error("version = 0x" + "f" * 5000 + "\n")  # hex: read, then shown short
    assert message.startswith("deep.toml:1: version: must be 1") and "0xffff" in message


def test_case4_huge_key_and_value_are_quoted_short():
    message = scene_error(SCENE.format(extra="k" * 1_000_000 + " = 1\n"))
    assert message.startswith("deep.toml:4: cells[0].kkkkkkkk") and "unknown key" in message
    message = scene_error(SCENE.format(extra="origin = [0, 0, '" + "x" * 1_000_000 + "']\n"))
    assert message.startswith('deep.toml:4: cells[0].origin[2]: must be a number; got "xxx')


# -- case 5: regexes that backtracked quadratically --------------------------------------


def test_case5_float_on_40kb_of_digits_then_a_non_digit():
    # 40 KB took the old _FLOAT 34 s; a few microseconds now
    assert parse_float("1" * 40_000 + "x") is None
    assert parse_float("-" + "1" * 40_000 + ".5e+0x") is None
    assert parse_float("1" * 40_000) == float("1" * 40_000)


@pytest.mark.parametrize("space", [" ", "\t"], ids=["spaces", "tabs"])
def test_case5_field_and_row_on_80kb_of_spaces_or_tabs(space):
    # 80 KB took the old FIELD and _ROW 18 s each; microseconds now
    run = space * 80_000
    m = FIELD.match("   +0x05c intensity        : " + run + "x")
    assert m.group(4) == run + "x"
    m = FIELD.match("   +0x05c intensity        : x" + run + "y" + run)
    assert m.group(4) == "x" + run + "y"
    m = _ROW.match("008673a8  " + "x" + run + "y" + run)
    assert m.group(2) == "x" + run + "y"
    assert _ROW.match("008673a8  " + run) is None


@pytest.mark.parametrize("space", [" ", "\t"], ids=["spaces", "tabs"])
def test_case5_60kb_lines_under_the_limit_are_parsed_in_linear_time(space):
    # just under MAX_LINE_CHARS, so the patterns themselves are exercised end to end
    run = space * 60_000
    cap = parse(dt_capture(intensity="1" * 40_000 + "x"))
    assert [d.code for d in cap.diagnostics] == ["not-a-number"]
    cap = parse(dt_capture(careful=True, intensity="5" + run + "5"))
    assert [d.code for d in cap.diagnostics] == ["not-a-number"]
    cap = parse("0:000> dd 008673a4 L1\n008673a4  00000001" + run + "x\n")
    # two values where L1 asked for one: the row is damaged, said, and its word not used
    assert [d.code for d in cap.diagnostics] == ["bad-row", "damaged"]
    assert "running past 008673a8" in cap.diagnostics[0].message
    cap = parse("0:000> dd 008673a4 L1\n008673a4  00000001" + run + "\n")
    assert cap.frames[0].num_static_lights == 1


def test_case5_line_longer_than_the_limit_is_reported_and_skipped():
    assert MAX_LINE_CHARS == 64 * 1024
    long = "   +0x05c intensity        : " + "7" * MAX_LINE_CHARS
    lines = dt_capture().splitlines()
    lines.insert(5, long)  # between two members of the dump
    lines.insert(1, "x" * MAX_LINE_CHARS)  # exactly at the limit: parsed (and ignored)
    cap = parse("\n".join(lines) + "\n")
    (diag,) = cap.diagnostics
    assert diag.code == "line-too-long" and diag.severity == "warning" and diag.line == 7
    assert f"{len(long):,} characters" in diag.message
    light = only_light(cap)
    assert light.intensity == 100.0 and light.cell_id == 0xA9B40105  # the rest still read


@pytest.mark.parametrize("unit", [" ", "\t", "1", "+0x0 a : "], ids=repr)
def test_case5_50mb_line_of_either_kind_is_skipped_unparsed(unit):
    # the old parser ran past 120 s on each; skipping costs a few searches a 64 KiB window
    line = unit * (50_000_000 // len(unit)) + "x"
    cap = parse(dt_capture() + line + "\n" + dt_capture(intensity="90"))
    (diag,) = cap.diagnostics
    assert diag.code == "line-too-long" and diag.line == dt_capture().count("\n") + 1
    assert f"{len(line):,} characters" in diag.message
    assert [l.intensity for l in cap.frames[0].lights] == [90.0]  # the second dump's


def test_case5_unterminated_text_fed_to_the_parser_is_dropped_at_once():
    parser = CaptureParser()
    assert parser.feed(" " * 60_000) == [] and parser.lines == 0  # the old one: 60,000²
    assert parser.feed("0:000> g\n" + " " * 60_000) == [] and parser.lines == 1


# -- case 6: values out of their type's range --------------------------------------------


@BOTH_PATHS
@pytest.mark.parametrize("text", ["1e308", "3.4028236e38", "-3.4028236e+038", "3.40283e+038",
                                  "1" * 400, "1e99999999999999999999"])
def test_case6_float32_out_of_range_is_an_error_naming_the_field(careful, text):
    cap = parse(dt_capture(careful, intensity=text))
    light = only_light(cap)
    assert light.intensity is None
    keeps_the_rest(light)
    (diag,) = cap.diagnostics
    assert diag.code == "out-of-range" and diag.line == line_of("intensity", careful)
    assert f"info.intensity {text[:40]!r}" in diag.message
    assert "a float32 holds -3.40282e+38 to 3.40282e+38" in diag.message


@BOTH_PATHS
@pytest.mark.parametrize("text", ["3.40282e+038", "-3.40282e+038", "3.4028235e+38",
                                  "3.40282347e+38", "3.4028234663852886e38", "1e-45"])
def test_case6_float32_max_as_printed_stays_valid(careful, text):
    cap = parse(dt_capture(careful, intensity=text))
    assert cap.diagnostics == []
    assert only_light(cap).intensity == float(text)


def test_case6_df_row_beyond_float32_is_out_of_range():
    cap = parse("0:000> dd 008673a4 L1\n008673a4  00000001\n"
                "0:000> df 008673a8+70+5c L2\n00867474         1e+039           4\n")
    light = only_light(cap)
    assert light.intensity is None and light.falloff == 4.0
    (diag,) = [d for d in cap.diagnostics if d.code != "missing-field"]  # a df of 2 fields
    assert diag.code == "out-of-range" and "info.intensity '1e+039'" in diag.message


@BOTH_PATHS
@pytest.mark.parametrize("text", ["٣١٢", "１２３", "۱.۵", "1_000", "ınf"])
def test_case6_non_ascii_digits_are_not_numbers(careful, text):
    assert parse_float(text) is None and parse_int(text) is None
    cap = parse(dt_capture(careful, intensity=text))
    light = only_light(cap)
    assert light.intensity is None
    keeps_the_rest(light)
    (diag,) = cap.diagnostics
    assert diag.code == "not-a-number" and f"info.intensity {text!r}" in diag.message


@BOTH_PATHS
def test_case6_non_ascii_digits_in_an_int_field_are_not_numbers(careful):
    cap = parse(dt_capture(careful, index="0n٣", cell="١٢٣"))
    light = only_light(cap)
    assert light.d3d_light_index is None and light.cell_id is None
    (diag,) = cap.diagnostics
    assert diag.code == "not-a-number"
    assert "d3dLightIndex '0n٣'" in diag.message and "cellID '١٢٣'" in diag.message


def test_case6_non_ascii_digits_name_no_address():
    assert parse_address("٣") is None and parse_address("1_0") is None
    assert parse_address(" 10") is None and parse_address("0x008672a0") == 0x008672A0
    assert evaluate("0n٣") is None and evaluate("0n3") == 3
    assert evaluate("@@c++(&Render::world_lights.static_lights[٣])") is None


@BOTH_PATHS
def test_case6_0n99999999999999999999_is_out_of_range_not_wrapped(careful):
    cap = parse(dt_capture(careful, index="0n99999999999999999999"))
    light = only_light(cap)
    assert light.d3d_light_index is None  # it was -2**63
    keeps_the_rest(light)
    (diag,) = cap.diagnostics
    assert diag.code == "out-of-range" and diag.line == line_of("index", careful)
    assert diag.message == (
        "static light 0: d3dLightIndex '0n99999999999999999999'"
        " (an i32 holds -2147483648 to 2147483647): out of range for its type, read as missing"
    )


@BOTH_PATHS
@pytest.mark.parametrize(
    "index,cell,bad",
    [("0n2147483648", "0xa9b40105", "d3dLightIndex"), ("0n-2147483649", "0xa9b40105", "d3dLightIndex"),
     ("0n-1", "0x100000000", "cellID"), ("0n-1", "0n-1", "cellID"),
     ("0n-1", "0n4294967296", "cellID")],
)
def test_case6_i32_and_u32_out_of_range(careful, index, cell, bad):
    cap = parse(dt_capture(careful, index=index, cell=cell))
    (diag,) = cap.diagnostics
    assert diag.code == "out-of-range" and diag.message.startswith(f"static light 0: {bad} '")
    light = only_light(cap)
    keeps_the_rest(light)
    assert (light.cell_id if bad == "cellID" else light.d3d_light_index) is None


@BOTH_PATHS
def test_case6_i32_and_u32_at_their_limits_stay_valid(careful):
    cap = parse(dt_capture(careful, index="0n-2147483648", cell="0xffffffff"))
    assert cap.diagnostics == []
    light = only_light(cap)
    assert light.d3d_light_index == -(2**31) and light.cell_id == 0xFFFFFFFF
    cap = parse(dt_capture(careful, index="0n2147483647", cell="0n4294967295"))
    assert cap.diagnostics == [] and only_light(cap).d3d_light_index == 2**31 - 1


def test_case6_count_out_of_range_is_reported_and_not_used():
    text = (
        "Breakpoint 0 hit\n"
        "   +0x000 ambient_color    : RGBColor\n"
        "      +0x000 r                : 0.2\n"
        "      +0x004 g                : 0.2\n"
        "      +0x008 b                : 0.2\n"
        "   +0x104 num_static_lights : 0n99999999999999999999\n"
        "   +0x35a8 num_dynamic_lights : 0n0\n"
    )
    cap = parse(text)
    (frame,) = cap.frames
    assert frame.num_static_lights is None and frame.ambient_color == (0.2, 0.2, 0.2)
    (diag,) = cap.diagnostics
    assert diag.code == "out-of-range" and diag.line == 6 and "num_static_lights" in diag.message


# -- case 7: messages quote a short stretch of the offending text ------------------------

BIG = 60_000  # under MAX_LINE_CHARS: these lines are parsed, and complained of


@pytest.mark.parametrize(
    "text,code",
    [
        (dt_capture(intensity="z" * BIG), "not-a-number"),
        (dt_capture(careful=True, intensity="1.#QNAN" + "0" * BIG), "non-finite"),
        (dt_capture(careful=True, intensity="nan(" + "a" * BIG + ")"), "non-finite"),
        ("Breakpoint 0 hit\n   +0x000 " + "L" * BIG + " : 5\n", "unknown-struct"),
        ("0:000> dt acclient!RenderLight 0x008673a8\n   +0x000 light : x\n+0x" + "g" * BIG + "\n",
         "malformed"),
        ("ACL1 " + "k" * BIG + " 1\n", "bad-record"),
        ("ACL1 hwslot 00000000 " + "0" * BIG + "\n", "not-a-number"),
        ("0:000> dt acclient!" + "T" * BIG + "\n", "unknown-struct"),
    ],
    ids=["garbage", "msvc-nan", "c99-nan", "member", "malformed", "record", "field", "type"],
)
def test_case7_messages_quote_at_most_80_characters(text, code):
    cap = parse(text)
    diags = [d for d in cap.diagnostics if d.code == code]
    assert diags, cap.diagnostics
    for d in diags:
        assert len(d.message) < 250, d.message
        assert re.search(r"[zLgkT0a]{81}", d.message) is None, d.message


# -- found on the way: address expressions and element headers ---------------------------


@pytest.mark.parametrize(
    "text",
    ["-" * 3000 + "1", "(" * 3000 + "1" + ")" * 3000, "@@masm(" * 3000 + "1" + ")" * 3000,
     "+".join(["1"] * 30_000)],
    ids=["signs", "parentheses", "masm", "long-sum"],
)
def test_expression_nesting_is_unknown_not_a_recursionerror(text):
    expected = 30_000 if text.startswith("1+") else None
    assert evaluate(text) == expected
    cap = parse(f"0:000> dt acclient!RenderLight {text[:MAX_LINE_CHARS - 40]}\n")
    assert cap.frames == []


def test_element_header_of_5000_digits_is_no_valueerror():
    text = HEAD.replace("0x008673a8 -r3", "-a1 0x008673a8 -r3")
    text += "[" + "9" * 5000 + "] @ 008673a8\n" + DT_LIGHT.format(index="0n-1", cell="0", intensity="7")
    assert only_light(parse(text)).intensity == 7.0


@pytest.mark.parametrize("word", ["7f800001", "ff800001", "7fbfffff", "7fc00000", "7f800000", "ff800000"])
def test_a_nan_or_infinity_dword_is_said_without_a_python_warning(word):
    # a signalling NaN widened to float64 sets numpy's invalid flag; the library must report
    # the light, not leave a RuntimeWarning for whoever calls it
    import warnings

    from conftest import world_records

    text = world_records(n_static=2, n_dynamic=1)
    bad = text.replace("42c80000", word, 1)
    assert bad != text
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        capture = read_text(bad.encode())
    assert [d.code for d in capture.diagnostics if d.severity == "error"] == ["non-finite"]
