"""Malformed photometric files: a PhotometryError naming the line and field, never a crash
or a hang (issue 4). Line numbers are 1-based, counted in the test files themselves."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from engine.errors import PhotometryError
from engine.photometry import IntensityDistribution, read_ies, read_ldt

from .builders import ldt_text, read_text

IES = read_text("isotropic_c_2002.ies")  # lines: 1 header, 2–3 keywords, 4 TILT, 5 counts,
# 6 ballast/watts, 7–8 vertical angles, 9 horizontal angle, 10–11 candela values
LDT = read_text("lambertian_isym1.ldt")  # 42 header lines, 24 C angles (43–66),
# 37 γ angles (67–103), 37 intensities (104–140)


def _ies_lines():
    return IES.splitlines()


def _with_line(text_lines, k, new):
    lines = list(text_lines)
    lines[k - 1] = new
    return "\n".join(lines)


@pytest.mark.parametrize(
    ("mutate", "line", "field"),
    [
        # truncated: the last candela line missing
        (lambda ls: "\n".join(ls[:10]), 10, "candela values"),
        # wrong counts: 20 vertical angles declared, 19 given → the horizontal angle 0 on
        # line 9 becomes vertical angle 20 and breaks the ascending order
        (lambda ls: _with_line(ls, 5, "1 -1 1 20 1 1 2 0 0 0"), 9, "vertical angles [20]"),
        # wrong counts: 18 declared → the 19th angle reads as the horizontal angle, and the
        # candela table then has one value too many
        (lambda ls: _with_line(ls, 5, "1 -1 1 18 1 1 2 0 0 0"), 11, "candela values"),
        # non-numeric
        (lambda ls: _with_line(ls, 6, "1 one 10"), 6, "future use"),
        (lambda ls: _with_line(ls, 5, "1 -1 1 19 1 1 2 0 0 x"), 5, "height"),
        # absurd counts
        (
            lambda ls: _with_line(ls, 5, "1 -1 1 1000000000 1 1 2 0 0 0"),
            5,
            "number of vertical angles",
        ),
        (
            lambda ls: _with_line(ls, 5, "1 -1 1 9000 9000 1 2 0 0 0"),
            5,
            "number of horizontal angles",
        ),
        (lambda ls: _with_line(ls, 5, "1 -1 1 19 1.5 1 2 0 0 0"), 5, "number of horizontal angles"),
        # wrong TILT
        (lambda ls: _with_line(ls, 4, "TILT NONE"), 4, "TILT"),
        (lambda ls: _with_line(ls, 4, "TILT="), 4, "TILT"),
        (lambda ls: _with_line(ls, 4, "TILT=../lamp.tlt"), 4, "TILT"),
        (lambda ls: _with_line(ls, 4, "TILT=INCLUDE"), 5, "number of tilt angles"),
        (lambda ls: "\n".join(ls[:3] + ls[4:]), 10, "TILT"),  # no TILT line at all
        # bad values
        (lambda ls: _with_line(ls, 5, "1 -1 1 19 1 7 2 0 0 0"), 5, "photometric type"),
        (lambda ls: _with_line(ls, 5, "1 -1 1 19 1 1 3 0 0 0"), 5, "units type"),
        (lambda ls: _with_line(ls, 5, "1 -2 1 19 1 1 2 0 0 0"), 5, "lumens per lamp"),
        (lambda ls: _with_line(ls, 5, "1 -1 nan 19 1 1 2 0 0 0"), 5, "candela multiplier"),
        (lambda ls: _with_line(ls, 5, "1 -1 1e999 19 1 1 2 0 0 0"), 5, "candela multiplier"),
        (lambda ls: _with_line(ls, 7, "0 20 10 30 40 50 60 70 80 90"), 7, "vertical angles [3]"),
        (
            lambda ls: _with_line(ls, 8, "100 110 120 130 140 150 160 170 190"),
            8,
            "vertical angles [19]",
        ),
        (lambda ls: _with_line(ls, 9, "45"), None, None),  # one plane: any angle is fine
        (
            lambda ls: _with_line(ls, 11, "100 100 100 100 100 100 100 100 -1"),
            11,
            "candela values [19]",
        ),
    ],
)
def test_malformed_ies_names_the_line(mutate, line, field):
    text = mutate(_ies_lines())
    if line is None:
        assert isinstance(read_ies(text), IntensityDistribution)
        return
    with pytest.raises(PhotometryError) as info:
        read_ies(text)
    assert info.value.line == line, str(info.value)
    assert info.value.field is not None and info.value.field.startswith(field), str(info.value)
    assert f"line {line}" in str(info.value)


def test_ies_unsupported_horizontal_range():
    text = read_text("cos4_c_1995.ies").replace("0 45 90 135 180", "0 45 90 135 150")
    with pytest.raises(PhotometryError) as info:
        read_ies(text)
    assert info.value.field == "horizontal angles" and info.value.line == 11


def _ldt_lines():
    return LDT.splitlines()


@pytest.mark.parametrize(
    ("mutate", "line", "field"),
    [
        (lambda ls: "\n".join(ls[:120]), 121, "luminous intensities"),  # truncated
        (lambda ls: "\n".join(ls[:20]), 21, "luminous area height C270"),
        (lambda ls: _with_line(ls, 3, "5"), 3, "symmetry indicator Isym"),
        (lambda ls: _with_line(ls, 3, "two"), 3, "symmetry indicator Isym"),
        (lambda ls: _with_line(ls, 4, "100000"), 4, "number of C planes Mc"),
        (lambda ls: _with_line(ls, 6, "-3"), 6, "number of gamma angles Ng"),
        # wrong counts: Ng = 38 takes the first intensity (318.31) as γ angle 38
        (lambda ls: _with_line(ls, 6, "38"), 104, "gamma angles [38]"),
        # Ng = 36: γ = 180 becomes an intensity, one intensity line is left over
        (lambda ls: _with_line(ls, 6, "36"), 139, "luminous intensities"),
        (lambda ls: _with_line(ls, 26, "0"), 26, "number of lamp sets"),
        (lambda ls: _with_line(ls, 29, "0"), 29, "total lamp flux, set 1"),
        (lambda ls: _with_line(ls, 24, "-1"), 24, "conversion factor"),
        (lambda ls: _with_line(ls, 13, "-5"), 13, "dimensions"),
        (lambda ls: _with_line(ls, 70, "1e5"), 70, "gamma angles [4]"),
        (lambda ls: _with_line(ls, 110, "abc"), 110, "luminous intensities [7]"),
        (lambda ls: "\n".join([*ls, "5", ""]), 141, "luminous intensities"),  # extra line
    ],
)
def test_malformed_ldt_names_the_line(mutate, line, field):
    with pytest.raises(PhotometryError) as info:
        read_ldt(mutate(_ldt_lines()))
    assert info.value.line == line, str(info.value)
    assert info.value.field.startswith(field), str(info.value)


def test_ldt_symmetry_planes_must_match_the_c_angles():
    # Isym 4 stores 0..90: with 15° steps that is 7 planes; C angles not starting at 0 fail.
    c = np.arange(5, 360, 15.0)
    g = np.array([0.0, 90.0])
    with pytest.raises(PhotometryError) as info:
        read_ldt(ldt_text(4, c, g, np.ones((7, 2))))
    assert info.value.field == "C angles" and info.value.line == 43
    with pytest.raises(PhotometryError) as info:  # Mc not divisible by 4
        read_ldt(ldt_text(4, np.arange(0, 360, 36.0), g, np.ones((3, 2))))
    assert info.value.field == "number of C planes Mc" and info.value.line == 4


@pytest.mark.parametrize("reader", [read_ies, read_ldt])
@pytest.mark.parametrize("text", ["", "\n\n\n", "\x00\xff garbage", "TILT=NONE", "1\n2\n3"])
def test_degenerate_inputs(reader, text):
    with pytest.raises(PhotometryError):
        reader(text)


# ------------------------------------------------------------------ fuzzing


_noise = st.text(alphabet=st.sampled_from(list("0123456789.-+eE ,\n\r\tTILNOE=[]x")), max_size=12)


def _mutations(base: str):
    """Text edits of a valid file: delete, insert, replace a span, or truncate."""

    @st.composite
    def edit(draw):
        text = base
        for _ in range(draw(st.integers(1, 4))):
            n = len(text)
            i = draw(st.integers(0, n))
            j = draw(st.integers(i, min(n, i + 20)))
            kind = draw(st.sampled_from(["delete", "insert", "replace", "truncate"]))
            if kind == "truncate":
                text = text[:i]
            elif kind == "delete":
                text = text[:i] + text[j:]
            else:
                piece = draw(_noise)
                text = text[:i] + piece + (text[i:] if kind == "insert" else text[j:])
        return text

    return edit()


def _check_total(reader, text):
    try:
        dist = reader(text)
    except PhotometryError as err:
        assert err.line is None or err.line >= 1
        return
    assert isinstance(dist, IntensityDistribution)
    assert np.all(np.isfinite(dist.table_cd)) and np.all(dist.table_cd >= 0)
    assert np.isfinite(dist.total_flux_lm())


_fuzz = settings(
    max_examples=150, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)


@_fuzz
@given(_mutations(read_text("asym_c_2019.ies")))
def test_fuzz_ies_never_crashes(text):
    _check_total(read_ies, text)


@_fuzz
@given(_mutations(read_text("asym_isym0.ldt")))
def test_fuzz_ldt_never_crashes(text):
    _check_total(read_ldt, text)


@_fuzz
@given(st.text(max_size=300))
def test_fuzz_random_text(text):
    _check_total(read_ies, text)
    _check_total(read_ldt, text)
