"""render: the numpy rasteriser (interpolation, the fragment clamp, the depth test), the two
views on the bundled hall, the ΔY map, and the errors.

The expected numbers of the clamp test are worked out by hand in its docstring.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aclight.errors import AclightError
from aclight.evaluate import assemble_scene, clipped_linear_mean, evaluate_frame
from aclight.parse import read_capture
from aclight.render import (
    RenderError,
    eye_position,
    picture,
    rasterize,
    render,
    shade,
)

ROOT = Path(__file__).resolve().parent.parent
HALL = ROOT / "aclight" / "data" / "holtburg-meeting-hall.log"
ENGINES = ["retail", "acdream", "acdream-fixd"]

# one big right triangle: vertex 0 top left, 1 top right, 2 bottom left (pixel coordinates)
TRIANGLE = np.array([[[10.0, 10.0], [390.0, 10.0], [10.0, 390.0]]])


@pytest.fixture(scope="module")
def hall():
    frame, _ = assemble_scene(read_capture(HALL))
    return evaluate_frame(frame, ENGINES)


@pytest.fixture(scope="module")
def hall_frame():
    frame, _ = assemble_scene(read_capture(HALL))
    return frame


# ----------------------------------------------------------------------------- rasteriser


def test_rasteriser_interpolates_each_channel():
    frags = rasterize(TRIANGLE, 400, 400)
    image, undefined = shade(frags, np.eye(3)[None], fragment_clamp=False)
    assert not undefined.any()
    np.testing.assert_allclose(image[12, 12], (1, 0, 0), atol=0.02)  # row, column
    np.testing.assert_allclose(image[12, 386], (0, 1, 0), atol=0.02)
    np.testing.assert_allclose(image[386, 12], (0, 0, 1), atol=0.02)
    # the centroid (136.67, 136.67) is within half a pixel of pixel (136, 136)'s centre
    np.testing.assert_allclose(image[136, 136], (1 / 3, 1 / 3, 1 / 3), atol=0.005)
    # beyond the hypotenuse x + y = 400, and outside the bounding box: background
    assert frags.triangle[300, 300] == -1 and np.isnan(image[300, 300]).all()
    assert frags.triangle[5, 200] == -1 and frags.triangle[200, 395] == -1
    # every pixel of the triangle adds up to 1 in weight
    np.testing.assert_allclose(frags.weights[frags.drawn].sum(-1), 1.0)
    # the triangle covers 380²/2 = 72 200 px², give or take its edge
    assert abs(frags.drawn.sum() - 72_200) < 400


def test_fragment_clamp_differs_from_vertex_saturation_as_the_math_says():
    """lit = 3 at vertex 0, 0 at the others, so lit = 3·λ₀ (λ₀ the barycentric weight).

    Over a triangle λ₀ has density 2(1 − λ) on [0, 1].
    acdream, min(3λ₀, 1) per pixel: saturated where λ₀ ≥ 1/3, a share (1 − 1/3)² = 4/9;
      mean = ∫₀^⅓ 3λ·2(1 − λ) dλ + ∫_⅓^1 2(1 − λ) dλ = 6(1/18 − 1/81) + 4/9 = 19/27 ≈ 0.704.
    retail, saturate each vertex (1, 0, 0) and interpolate: a linear ramp, mean 1/3, and
      only vertex 0's own corner reaches 1.
    """
    saturated_share, clamp_mean, ramp_mean = 4 / 9, 19 / 27, 1 / 3
    np.testing.assert_allclose(clipped_linear_mean([0.0, 0.0, 3.0]), clamp_mean)  # §8's closed form agrees
    frags = rasterize(TRIANGLE, 400, 400)
    lit = np.array([[[3.0] * 3, [0.0] * 3, [0.0] * 3]])
    clamped, _ = shade(frags, lit, fragment_clamp=True)
    ramp, _ = shade(frags, np.minimum(lit, 1.0), fragment_clamp=False)
    c, r = clamped[frags.drawn, 0], ramp[frags.drawn, 0]
    share = (c >= 1.0 - 1e-12).mean()
    assert share > 1 / 3
    assert share == pytest.approx(saturated_share, rel=0.02)
    assert c.mean() == pytest.approx(clamp_mean, rel=0.02)
    assert r.mean() == pytest.approx(ramp_mean, rel=0.02)
    assert (r >= 1.0 - 1e-12).mean() < 0.001
    # the same triangle, twice as bright under the fragment clamp
    assert c.mean() / r.mean() == pytest.approx(clamp_mean / ramp_mean, rel=0.03)
    # the clamp leaves nothing above 1, and the unclamped interpolation would have
    assert c.max() <= 1.0 and shade(frags, lit, fragment_clamp=False)[0][frags.drawn].max() > 2.9


def test_nan_vertex_value_marks_its_triangle_undefined():
    frags = rasterize(np.concatenate([TRIANGLE, TRIANGLE[:, :, ::-1] + [[0, 0]]]), 400, 400)
    values = np.array([[[0.5] * 3] * 3, [[0.5] * 3, [np.nan, 0.5, 0.5], [0.5] * 3]])
    image, undefined = shade(frags, values, fragment_clamp=True)
    assert undefined.sum() == (frags.triangle == 1).sum() > 0
    assert not undefined[frags.triangle == 0].any()


def test_depth_test_keeps_the_nearer_triangle_in_either_order():
    near = np.array([[[0.0, 0.0], [100.0, 0.0], [0.0, 100.0]]])
    far = near.copy()
    for order in ((near, far, [1.0, 0.5]), (far, near, [0.5, 1.0])):
        xy = np.concatenate(order[:2])
        inv_w = np.repeat(np.array(order[2])[:, None], 3, axis=1)
        frags = rasterize(xy, 100, 100, inv_w=inv_w)
        nearer = int(np.argmax(order[2]))
        assert (frags.triangle[frags.drawn] == nearer).all()


def test_perspective_correct_weights():
    """An edge from z = 1 to z = 3 (1/z = 1 and 1/3): at the screen midpoint between them
    the point is at 1/z = 2/3, i.e. z = 1.5, a quarter of the way along in 3-D."""
    xy = np.array([[[0.0, 0.0], [200.0, 0.0], [0.0, 200.0]]])
    inv_w = np.array([[1.0, 1 / 3, 1.0]])
    frags = rasterize(xy, 200, 200, inv_w=inv_w)
    w = frags.weights[0, 99:101].mean(0)  # row 0 is within half a pixel of the edge 0–1
    assert w[1] == pytest.approx(0.25, abs=0.01)


# ----------------------------------------------------------------------------- the hall


def test_render_hall_plan_and_eye_png_and_svg(hall, tmp_path):
    for view in ("plan", "eye"):
        for suffix in (".png", ".svg"):
            out = tmp_path / f"hall-{view}{suffix}"
            info = render(hall, ENGINES, out, view=view, size=240)
            head = out.read_bytes()[:200]
            assert out.stat().st_size > 10_000
            assert head.startswith(b"\x89PNG") if suffix == ".png" else b"<svg" in out.read_bytes()[:2000]
            assert info.path == out and info.view == view
            titles = info.panels
            assert len(titles) == 5 and len(info.pixels) == 5 and len(info.undefined) == 5
            assert titles[0].startswith("retail")
            assert "acdream" in titles[1] and "darkest" in titles[1]
            assert "acdream" in titles[2] and "brightest" in titles[2]
            assert titles[3].startswith("acdream-fixd")
            assert titles[4].startswith("ΔY acdream − retail")
            assert min(info.pixels) > 0.2 * 240 * 180 and sum(info.undefined) == 0


def test_png_panel_is_size_pixels_wide(hall, tmp_path):
    import matplotlib.image

    out = tmp_path / "two.png"
    render(hall, ["retail"], out, size=300)  # retail + ΔY: 2 panels of 4 in at 75 dpi
    height, width = matplotlib.image.imread(out).shape[:2]
    assert abs(width - (2 * 0.15 + 2 * 4.0 + 0.15) * 75) <= 1  # margins, 2 panels, the gap


def test_delta_is_zero_where_engines_agree_and_not_elsewhere(hall):
    same = picture(hall, ["retail"], reference="retail", size=200).panels[-1]
    drawn = np.isfinite(same.delta)
    assert drawn.sum() > 1000
    assert (same.delta[drawn] == 0).all()
    assert "against itself" in same.title
    other = picture(hall, ["retail", "acdream-fixd"], size=200).panels[-1]
    assert other.title.startswith("ΔY acdream-fixd − retail")
    assert np.nanmax(other.delta) > 5  # Fix D's fragment clamp brightens the hall's floor


def test_family_panels_bound_the_delta_member(hall):
    """acdream's darkest panel is never brighter than its brightest one, wall by wall."""
    pic = picture(hall, ["acdream"], size=200)
    dark, bright = pic.panels[0].rgb, pic.panels[1].rgb
    drawn = pic.layout.fragments.drawn
    y = np.asarray([0.2126, 0.7152, 0.0722])
    owner = np.concatenate([np.full(s.positions.shape[0], i) for i, s in enumerate(pic.layout.surfaces)])
    which = owner[pic.layout.fragments.triangle[drawn]]
    for i, s in enumerate(pic.layout.surfaces):
        mine = which == i
        if mine.any():
            assert (dark[drawn][mine] @ y).mean() <= (bright[drawn][mine] @ y).mean() + 1e-9, s.wall.name


def test_plan_unfolds_every_wall_flat_without_overlap(hall):
    """Unfolding is an isometry and no surface hides another: pixels per m² are the same
    for every large wall and floor (edge pixels aside)."""
    pic = picture(hall, ["retail"], size=480)
    frags = pic.layout.fragments
    owner = np.concatenate([np.full(s.positions.shape[0], i) for i, s in enumerate(pic.layout.surfaces)])
    counts = np.bincount(owner[frags.triangle[frags.drawn]], minlength=len(pic.layout.surfaces))
    density = [counts[i] / s.wall.area for i, s in enumerate(pic.layout.surfaces) if s.wall.area >= 20]
    assert len(density) >= 10
    assert max(density) / min(density) < 1.08
    kinds = {s.kind for s in pic.layout.surfaces}
    assert kinds == {"floor", "wall"}  # ceilings left out, and said
    assert any("ceilings" in n for n in pic.notes)
    names = {text.split()[0] for text, *_ in pic.layout.labels}
    assert {"c0100/w0", "c0100/w3", "c0100/w4"} <= names
    assert any(dyn for *_, dyn in pic.layout.lights) and any(not dyn for *_, dyn in pic.layout.lights)


def test_eye_view_sees_the_hall_and_looks_where_told(hall):
    eye = eye_position(hall)
    viewer = hall.lights.lights.position[hall.lights.lights.is_dynamic & (hall.lights.lights.intensity == 2.25)][0]
    np.testing.assert_allclose(eye, viewer + [0, 0, -0.3])
    pic = picture(hall, ["retail"], view="eye", size=200)
    names = {s.wall.name for s in pic.layout.surfaces}
    frags = pic.layout.fragments
    owner = np.concatenate([np.full(s.positions.shape[0], i) for i, s in enumerate(pic.layout.surfaces)])
    seen = {pic.layout.surfaces[i].wall.name for i in np.unique(owner[frags.triangle[frags.drawn]])}
    assert "c0100/w4" in seen and "c0100/w5" in seen and seen <= names
    assert frags.drawn.all()  # inside a closed room every pixel shows a surface
    up = picture(hall, ["retail"], view="eye", size=200, look_at=eye + [0, 0, 10]).layout
    centre = up.fragments.triangle[75, 100]
    owner_up = np.concatenate([np.full(s.positions.shape[0], i) for i, s in enumerate(up.surfaces)])
    assert up.surfaces[owner_up[centre]].wall.name == "c0100/w5"  # the ceiling overhead


# ----------------------------------------------------------------------------- errors


def test_bad_suffix_is_a_render_error(hall, tmp_path):
    with pytest.raises(RenderError, match=r"\.png or \.svg.*'\.jpg'"):
        render(hall, ENGINES, tmp_path / "hall.jpg")
    assert not (tmp_path / "hall.jpg").exists()
    assert issubclass(RenderError, AclightError)


def test_eye_view_without_viewer_light_is_a_render_error(hall_frame, tmp_path):
    lights = [l for l in hall_frame.lights if not (l.list == "dynamic" and l.intensity == pytest.approx(2.25))]
    assert len(lights) == len(hall_frame.lights) - 1
    dark = evaluate_frame(hall_frame.model_copy(update={"lights": lights}), ["retail", "acdream-fixd"])
    with pytest.raises(RenderError, match="--view plan") as caught:
        render(dark, ["retail", "acdream-fixd"], tmp_path / "eye.png", view="eye")
    assert "\n" not in str(caught.value)
    assert render(dark, ["retail", "acdream-fixd"], tmp_path / "plan.png").pixels[0] > 0


def test_other_errors(hall, tmp_path):
    with pytest.raises(RenderError, match="not evaluated"):
        render(hall, ["d3d-naive"], tmp_path / "x.png")
    with pytest.raises(RenderError, match="view"):
        render(hall, ENGINES, tmp_path / "x.png", view="side")  # type: ignore[arg-type]
    with pytest.raises(RenderError, match="look_at"):
        render(hall, ENGINES, tmp_path / "x.png", view="eye", look_at=(1, 2))
    with pytest.raises(RenderError, match="cannot write"):
        render(hall, ["retail"], tmp_path / "missing" / "x.png")


def test_matplotlib_is_not_imported_with_the_module():
    code = "import sys, aclight.render; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_cli_render_and_diff_render_write_pictures(tmp_path):
    from typer.testing import CliRunner

    from aclight.cli import app

    runner = CliRunner()
    hall = str(Path(__file__).resolve().parents[1] / "aclight" / "data" / "holtburg-meeting-hall.log")
    out = tmp_path / "plan.png"
    result = runner.invoke(app, ["render", hall, "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and "picture written to" in result.stderr
    svg = tmp_path / "diff.svg"
    result = runner.invoke(app, ["diff", hall, "--b", "acdream-fixd", "--render", str(svg)])
    assert result.exit_code == 1 and svg.read_text().lstrip().startswith("<?xml")
    bad = runner.invoke(app, ["render", hall, "-o", str(tmp_path / "x.gif")])
    assert bad.exit_code == 2 and ".png or .svg" in bad.stderr
