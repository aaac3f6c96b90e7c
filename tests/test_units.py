"""The one quantity parser (vdesign.units): look-alike characters, refused characters, bounded work.

Expected values are closed forms: the SI factor of each unit written out in the test (1 mm = 1e-3 m, 1 kPa =
1e3 Pa, ...), the sign flip of a minus, Python's own float arithmetic for exponent towers, and ``len(str(n))``
for digit counts.
"""

from __future__ import annotations

import math
import time
import unicodedata

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vdesign.units import MAX_LENGTH, UnitError, digit_count, normalise, quantity, to_si

# unit spelling -> (SI unit, factor to SI), from the SI definitions of the prefixes and units
UNITS = {
    "mm": ("m", 1e-3),
    "m": ("m", 1.0),
    "um": ("m", 1e-6),
    "kPa": ("Pa", 1e3),
    "bar": ("Pa", 1e5),
    "N": ("N", 1.0),
    "kN": ("N", 1e3),
    "Hz": ("Hz", 1.0),
    "g": ("kg", 1e-3),
}
DASHES = "\u2212\u2013\u2012\u2014\u2010\u2011\u2015\ufe63\uff0d\ufe58"
SPACES = "\u00a0\u2009\u202f\u2007\u2002\u3000"
LOOKALIKES = set(
    DASHES + SPACES + "\u200b\u200c\u200d\u2060\ufeff\u00b5\u03bc\u00d7\u00b7\u22c5\u2219\u00f7\u2215\u2044"
)
SUPERSCRIPTS = set("\u207b\u207a\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079")
ALLOWED_ASCII = set("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789 .+-*/^()_%\u00b0\t")

to_si("1 m", "m")  # pint loads once (about a second), outside hypothesis's per-example deadline

magnitudes = st.floats(min_value=1e-6, max_value=1e6, allow_nan=False, allow_infinity=False)


@given(dash=st.sampled_from(DASHES), value=magnitudes, unit=st.sampled_from(sorted(UNITS)), gap=st.booleans())
def test_every_dash_is_a_minus_sign(dash: str, value: float, unit: str, gap: bool) -> None:
    si, factor = UNITS[unit]
    text = f"{dash}{' ' if gap else ''}{value!r} {unit}"
    assert to_si(text, si) == pytest.approx(-value * factor, rel=1e-12)


@given(space=st.sampled_from(SPACES), value=magnitudes, unit=st.sampled_from(sorted(UNITS)))
def test_every_space_separates(space: str, value: float, unit: str) -> None:
    si, factor = UNITS[unit]
    assert to_si(f"{value!r}{space}{unit}", si) == pytest.approx(value * factor, rel=1e-12)


@given(micro=st.sampled_from("\u00b5\u03bc"), times=st.sampled_from("\u00d7\u00b7\u22c5\u2219*"), value=magnitudes)
def test_micro_signs_and_multiplication_dots(micro: str, times: str, value: float) -> None:
    assert to_si(f"{value!r} {micro}m", "m") == pytest.approx(value * 1e-6, rel=1e-12)
    assert to_si(f"{value!r} mm {times} 2", "m") == pytest.approx(value * 2e-3, rel=1e-12)


@pytest.mark.parametrize(
    ("text", "unit", "expected"),
    [
        ("2 m\u00b2", "m^2", 2.0),
        ("3 m\u00b3/s", "m^3/s", 3.0),
        ("5 s\u207b\u00b9", "1/s", 5.0),
        ("4 mm/s\u00b3", "m/s^3", 4e-3),
        ("\uff11\uff17 mm", "m", 0.017),  # fullwidth digits
    ],
)
def test_superscripts_and_fullwidth(text: str, unit: str, expected: float) -> None:
    assert to_si(text, unit) == pytest.approx(expected, rel=1e-12)


def _silently_droppable(c: str) -> bool:
    return c in ALLOWED_ASCII or c in LOOKALIKES or c in SUPERSCRIPTS or ("\uff01" <= c <= "\uff5e")


@settings(max_examples=300)
@given(c=st.characters(blacklist_categories=("Cs",)).filter(lambda c: not _silently_droppable(c)))
def test_any_other_character_is_refused_by_name(c: str) -> None:
    """No character outside the documented set reaches pint, where it might be dropped (as U+2212 was)."""
    with pytest.raises(UnitError) as info:
        to_si(f"17{c}5 mm", "m")
    message = str(info.value)
    assert repr(c) in message or unicodedata.name(c, f"U+{ord(c):04X}") in message


@pytest.mark.parametrize(
    "text",
    [
        "__import__(...)",
        "__import__('os').system('true')",
        "17 mm.to('m')",
        "17 mm.magnitude",
        "mm(2)",
        "exp(3) m",
        "[17] mm",
        "{17} mm",
        "17 mm; 3",
        "17 mm, 3",
        "17 == 17",
        "lambda: 1",
        "17 mm\n3",
        "",
        "   ",
    ],
)
def test_hostile_strings_give_a_reason(text: str) -> None:
    with pytest.raises(UnitError) as info:
        to_si(text, "m")
    message = str(info.value)
    assert message and message.split(":")[-1].strip() and "\n" not in message


@settings(max_examples=60, deadline=None)
@given(a=st.integers(2, 10**6), b=st.integers(2, 10**6), c=st.integers(1, 10**6), spell=st.sampled_from(["**", "^"]))
def test_exponent_towers_are_bounded(a: int, b: int, c: int, spell: str) -> None:
    """``a**b**c`` either gives Python's float value or a UnitError, at once (never a big-integer hang)."""
    try:
        expected: float | None = float(a) ** (float(b) ** float(c))
    except OverflowError:
        expected = None
    start = time.perf_counter()
    try:
        value: float | None = to_si(f"{a}{spell}{b}{spell}{c} m", "m")
    except UnitError:
        value = None
    assert time.perf_counter() - start < 0.5
    if expected is None or not math.isfinite(expected):
        assert value is None
    else:
        assert value == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize(
    "text", ["2**1000000 m", "10**10**10 m", "(((10**20)**20)**20)**20 m", "1_0**1_0**1_0 m", "9e9**9e9 m"]
)
def test_the_issue_hangs_are_refused_at_once(text: str) -> None:
    start = time.perf_counter()
    with pytest.raises(UnitError, match="out of range"):
        to_si(text, "m")
    assert time.perf_counter() - start < 0.5


@given(extra=st.integers(1, 5000))
def test_long_strings_are_refused_before_pint(extra: int) -> None:
    with pytest.raises(UnitError, match=f"at most {MAX_LENGTH}"):
        to_si("1" * (MAX_LENGTH + extra - 3) + " mm", "m")


@pytest.mark.parametrize("text", ["17 mm / 0", "1/0 m", "17 mm / (3 - 3)", "0**-1 m"])
def test_division_by_zero(text: str) -> None:
    with pytest.raises(UnitError, match="zero|out of range"):
        to_si(text, "m")


@given(n=st.integers(min_value=2**63, max_value=10**1000) | st.integers(max_value=-(2**63) - 1, min_value=-(10**1000)))
def test_integers_beyond_64_bits_are_out_of_range(n: int) -> None:
    """The TOML spec's 64-bit integers: a 300-digit bare number is an error, not 1e300."""
    with pytest.raises(UnitError, match=f"{len(str(abs(n)))} digits is out of range"):
        to_si(n, "m")


@given(n=st.integers(min_value=-(2**63), max_value=2**63 - 1))
def test_64_bit_integers_are_numbers(n: int) -> None:
    assert to_si(n, "m") == float(n)


@given(n=st.integers(min_value=-(10**400), max_value=10**400))
def test_digit_count_matches_the_decimal_text(n: int) -> None:
    assert digit_count(n) == len(str(abs(n)))


@given(value=st.sampled_from([True, False]), unit=st.sampled_from(["m", "Pa", ""]))
def test_booleans_are_not_quantities(value: bool, unit: str) -> None:
    with pytest.raises(UnitError, match="boolean"):
        to_si(value, unit)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("17E-3 m", 0.017),  # an exponent's digits are not integer literals
        ("1.5e+2 mm", 0.15),
        ("17. mm", 0.017),
        (".5 m", 0.5),
        ("1_000 mm", 1.0),
        ("-17 mm", -0.017),
        ("17 mm - 3 mm", 0.014),
        ("10**-3 m", 1e-3),
        ("(17) mm", 0.017),
    ],
)
def test_honest_spellings_keep_their_value(text: str, expected: float) -> None:
    assert to_si(text, "m") == pytest.approx(expected, rel=1e-12)


def test_normalise_and_quantity_agree_with_ascii() -> None:
    assert normalise("\u221217\u2009\u00b5m") == "-17 um"
    assert quantity("\u20135 mm") == quantity("-5 mm")


@settings(max_examples=60)
@given(
    head=st.integers(1, 999),
    tail=st.integers(0, 999),
    gap=st.sampled_from([" ", "  ", "\u00a0", "\u2009", "\u202f", "\u2000", "\u3000"]),
)
def test_numbers_side_by_side_are_refused_not_multiplied(head: int, tail: int, gap: str) -> None:
    """A digit-group space ("17 500 Pa", ISO 80000-1 7.3.1) would reach pint as an implicit product (8500 Pa):
    the reader means 17500, pint computes 17*500, so neither reading is taken."""
    with pytest.raises(UnitError) as info:
        to_si(f"{head}{gap}{tail:03d} Pa", "Pa")
    assert "side by side" in str(info.value)


@pytest.mark.parametrize(("text", "unit", "expected"), [("19.5 1/s", "1/s", 19.5), ("3 1 / s", "1/s", 3.0)])
def test_a_reciprocal_unit_after_a_number_is_a_unit(text: str, unit: str, expected: float) -> None:
    # "1/s" is the unit s^-1 (as the thesis writes the SMC's lambda), not a second number
    assert to_si(text, unit) == expected
