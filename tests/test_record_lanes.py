"""The two ways a batch of `ACL1 mem` records is decoded give the same capture.

Records that each cover a whole light slot (what the scripts write) are read where they lie;
anything else (part of a slot, a slot dumped twice, a NaN, a missing slot, a bad count) goes
through the per-hit memory image, which names each problem. Whatever the records, the JSON
document and the diagnostics must not depend on which way was taken.
"""

from __future__ import annotations

import io

import numpy as np
import pytest
from conftest import DYNAMIC0, SLOT, STATIC0, WORLD, f, light_words, mem_records
from hypothesis import given, settings
from hypothesis import strategies as st

from aclight.parse import FrameStream, image, write_json

MUTATIONS = (
    "none", "drop-slot", "dump-twice", "split-slot", "nan-float", "nan-int", "bad-type",
    "count-high", "no-count", "header-twice", "past-end", "stray-word", "no-header",
)


def _hit(k: int, n_static: int, n_dynamic: int, mutation: str, slot: int) -> str:
    header = [f(0.2 + 0.01 * k)] * 3 + [0] * 7
    text = "ACL1 begin DrawEnvCell\n"
    if mutation != "no-header":
        text += mem_records(WORLD, header)
    if mutation == "header-twice":
        text += mem_records(WORLD + 4, [f(0.5)] * 2)
    count = 61 if mutation == "count-high" else n_static
    if mutation != "no-count":
        text += mem_records(WORLD + 0x104, [count])
    text += mem_records(WORLD + 0x35A8, [n_dynamic])
    slots = [(STATIC0 + i * SLOT, light_words(pos=(10.0 + i + k, 20.0, 2.0))) for i in range(n_static)]
    slots += [
        (DYNAMIC0 + j * SLOT, light_words(color=(1.0, 1.0, 1.0), intensity=2.25, d3d_index=j,
                                          d3d={"type": 1, "diffuse": (2.25, 2.25, 2.25, 1.0), "range": 6.0}))
        for j in range(n_dynamic)
    ]
    target = slot % len(slots) if slots else None
    for i, (address, words) in enumerate(slots):
        if i == target:
            if mutation == "drop-slot":
                continue
            if mutation == "nan-float":
                words = list(words)
                words[0xCC // 4] = 0x7FC00001  # LIGHTINFO.intensity
            if mutation == "nan-int":
                words = list(words)
                words[0x68 // 4] = 0x7FC00001  # d3dLightIndex: an int, not a NaN
            if mutation == "bad-type":
                words = list(words)
                words[0x70 // 4] = 7  # LIGHTINFO.type
            if mutation == "split-slot":
                text += mem_records(address, words[:20]) + mem_records(address + 80, words[20:])
                continue
        text += mem_records(address, words)
        if i == target and mutation == "dump-twice":
            text += mem_records(address, light_words(pos=(99.0, 1.0, 2.0)))
    if mutation == "past-end":
        text += mem_records(WORLD + 15980 - 8, [1, 2, 3, 4])
    if mutation == "stray-word":
        text += mem_records(WORLD + 0x40, [5])
    return text + "ACL1 end DrawEnvCell\n"


def _document(text: str) -> str:
    out = io.StringIO()
    write_json(FrameStream(io.BytesIO(text.encode()), "lanes.log"), out)
    return out.getvalue()


hits = st.lists(
    st.tuples(
        st.integers(0, 5), st.integers(0, 2), st.sampled_from(MUTATIONS), st.integers(0, 9)
    ),
    min_size=1,
    max_size=6,
)


@settings(max_examples=60, deadline=None)
@given(hits)
def test_the_lanes_agree(batch):
    text = "".join(_hit(k, *h) for k, h in enumerate(batch))
    fast = _document(text)
    original = image._SlotRecords.of
    image._SlotRecords.of = staticmethod(lambda images: None)
    try:
        careful = _document(text)
    finally:
        image._SlotRecords.of = original
    assert fast == careful


@pytest.fixture
def taken(monkeypatch):
    """Each batch's decode, as (offered the direct lane, decoded by it)."""
    seen = []
    original = image._decode

    def spy(images, report, direct):
        out = original(images, report, direct)
        seen.append((direct is not None, out is not None))
        return out

    monkeypatch.setattr(image, "_decode", spy)
    return seen


def test_whole_slot_records_take_the_direct_lane(taken):
    """Without this the test above could pass with a lane that never runs."""
    doc = _document("".join(_hit(k, 3, 2, "none", 0) for k in range(4)))
    assert taken[0] == (True, True)
    assert '"lights":[' in doc and doc.count('"list":"dynamic"') == 8


def test_a_problem_sends_the_batch_to_the_image(taken):
    doc = _document(_hit(0, 3, 0, "none", 0) + _hit(1, 3, 0, "bad-type", 1))
    assert taken == [(True, False), (False, True)]
    assert "LIGHTINFO.type 7" in doc


def test_the_finite_check_covers_every_float_column():
    """The direct lane checks the layout's float words for NaN and infinity and then skips
    the columns' own check: the two must name the same fields, in both lists."""
    for first in (image._STATIC0, image._DYNAMIC0):
        assert np.array_equal(image._FLOAT_WORD[first + image._ALL_WORDS], image._FLOAT_COLS)
