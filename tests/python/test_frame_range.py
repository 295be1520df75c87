"""core/frame_range.py: the one --frames grammar of bake and render, and its limits."""

import os
import sys

import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "addon"))

from halfjoint_fatigue.core import frame_range as fr  # noqa: E402  (addon/ on sys.path above)


@pytest.mark.parametrize(
    "text, expected",
    [
        ("1:60", (1, 60)),
        (" 1 : 60 ", (1, 60)),
        ("-10:-2", (-10, -2)),
        ("+3:3", (3, 3)),
        ("-1048574:1048574", (fr.MIN_FRAME, fr.MAX_FRAME)),
    ],
)
def test_accepted(text, expected):
    assert fr.parse(text) == expected


def test_none_is_the_scenes_range():
    assert fr.parse(None) is None


@pytest.mark.parametrize("text", ["12", "1:", ":5", "1:2:3", "1.5:3", "a:b", "", "1-5", "0x1:2"])
def test_bad_grammar_names_the_option_and_the_text(text):
    with pytest.raises(fr.FrameRangeError, match=r"--frames must be A:B with integers"):
        fr.parse(text)


def test_end_before_start():
    with pytest.raises(fr.FrameRangeError, match="the end comes before the start"):
        fr.parse("9:3")


def test_blender_frame_limit_is_refused_with_the_numbers():
    # Blender clamps frame_set(2000000) to 1048574: those frames would be mislabelled.
    with pytest.raises(fr.FrameRangeError, match=r"frame 2000000 is outside .*-1048574\.\.1048574"):
        fr.parse("2000000:2000002")
    with pytest.raises(fr.FrameRangeError, match="frame 1048575"):
        fr.parse("1:1048575")
    with pytest.raises(fr.FrameRangeError, match="frame -1048575"):
        fr.parse("-1048575:0")
    with pytest.raises(fr.FrameRangeError, match="--frame 1048575"):
        fr.parse_frame("1048575")


def test_size_cap_counts_frames_times_half_joints_and_the_frame_overhead():
    per_frame = 10 + fr.FRAME_OVERHEAD
    fr.check_size(1, 100, 10)
    fr.check_size(1, fr.MAX_CELLS // per_frame, 10)  # at the cap
    n = fr.MAX_CELLS // per_frame + 1
    with pytest.raises(fr.FrameRangeError) as exc:
        fr.check_size(1, n, 10)
    msg = str(exc.value)
    assert f"{n} frames x (10 half-joints + {fr.FRAME_OVERHEAD}) = {n * per_frame}" in msg
    assert f"cap of {fr.MAX_CELLS}" in msg and f"at most {n - 1} frames" in msg
    # Blender's whole frame range on a one-dof rig is too much too (the per-frame part).
    with pytest.raises(fr.FrameRangeError):
        fr.check_size(fr.MIN_FRAME, fr.MAX_FRAME, 2)


def test_bake_render_and_analyze_share_the_grammar():
    from halfjoint_cli import analyze, bake, render
    from halfjoint_cli.main import UsageError

    for text in ("1:60", " -4 : 7 "):
        expected = list(fr.parse(text))
        assert bake.parse_frames(text) == render.parse_frames(text) == expected
        assert analyze.parse_frames(text) == expected
    for bad in ("12", "9:3", "1:2000000", "1.0:2"):
        for mod in (bake, render, analyze):
            with pytest.raises(UsageError, match="--frames"):
                mod.parse_frames(bad)
