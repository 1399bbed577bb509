"""Beds from files and from the settled-bed cache (dem.packing).

Packing files: one reader for check and run, bounded in bytes, balls and time, refusing what
is not a regular file, overlapping balls and rows that do not match the header. The cache: a
bed is keyed by everything that shapes it, its settling tolerance and time budget included,
and a bed that never came to rest is not stored.
"""

import numpy as np
import pytest

import dem.packing as packing_module
from dem.model import Container, Drive, Elastic, Friction, build_model, rayleigh_time
from dem.packing import (
    Packing,
    PackingError,
    bed_key,
    check_overlaps,
    load_packing,
    read_packing,
    settled_bed,
)

R = 1.0e-3
STEEL = Elastic(7800.0, 2.06e11, 0.3)
PMMA = Elastic(1190.0, 1.204e9, 0.37)


# ---------------------------------------------------------------- format
def write(path, text, encoding="utf-8"):
    path.write_text(text, encoding=encoding)
    return path


def test_packing_format_comments_extra_columns_bom(tmp_path):
    text = ("# exported by another DEM code, units m\n"
            "ID, Radius , X,y,Z\n"              # any order, any case, spaces, an extra column
            "\n"
            "7,0.001,0.0,0.0,0.001\n"
            "  # a comment between rows, with a \"quote, that opens nothing\n"
            "8,0.0005,0.005,0.0,0.001\n")
    for name, encoding in (("plain.csv", "utf-8"), ("bom.csv", "utf-8-sig")):
        p = load_packing(write(tmp_path / name, text, encoding))
        np.testing.assert_array_equal(p.positions, [[0.0, 0.0, 0.001], [0.005, 0.0, 0.001]])
        np.testing.assert_array_equal(p.radius, [0.001, 0.0005])
        np.testing.assert_array_equal(p.lines, [4, 6])
    pos, rad = read_packing(tmp_path / "bom.csv")  # what a run reads
    np.testing.assert_array_equal(pos, p.positions)
    np.testing.assert_array_equal(rad, p.radius)


@pytest.mark.parametrize("text, needle", [
    ("x,y,z,radius\n0,0,0.001,0.001,5\n", "line 2: 5 values, but the header names 4 columns"),
    ("x,y,z,radius,id\n0,0,0.001,0.001\n", "line 2: 4 values, but the header names 5 columns"),
    ("x,y,z,r\n0,0,0.001,0.001\n", "missing: radius"),
    ("x,y,z,radius\n0,0,nan,0.001\n", "line 2: z = 'nan' is not finite"),
    ("x,y,z,radius\n0,0,0.001,0\n", "line 2: radius = 0.0 must be > 0"),
    ("# only a comment\n", "empty packing file"),
    ("x,y,z,radius\n# no balls\n", "header but no particles"),
])
def test_packing_format_refusals_name_the_line(tmp_path, text, needle):
    with pytest.raises(PackingError) as info:
        read_packing(write(tmp_path / "bed.csv", text))
    assert needle in info.value.problem and "\n" not in str(info.value)


def test_packing_not_utf8(tmp_path):
    (tmp_path / "bed.csv").write_bytes(b"x,y,z,radius\n0,0,0.001,\xff\n")
    with pytest.raises(PackingError, match="not UTF-8"):
        read_packing(tmp_path / "bed.csv")


def test_packing_caps_count_and_bytes(tmp_path, monkeypatch):
    path = write(tmp_path / "bed.csv", "x,y,z,radius\n" + "".join(f"{3 * k}e-3,0,1e-3,1e-3\n" for k in range(4)))
    assert len(read_packing(path)[1]) == 4
    monkeypatch.setattr(packing_module, "MAX_PACKING_COUNT", 3)
    with pytest.raises(PackingError, match="more than 3 particles"):
        read_packing(path)
    monkeypatch.setattr(packing_module, "MAX_PACKING_BYTES", 40)
    with pytest.raises(PackingError, match="above the limit of 40 bytes"):
        read_packing(path)


# ---------------------------------------------------------------- overlaps
def overlap_error(positions, radius):
    """The refusal of check_overlaps, or None when the bed passes."""
    p = Packing(np.asarray(positions, float), np.asarray(radius, float), np.arange(len(radius)) + 2)
    try:
        check_overlaps(p)
    except ValueError as exc:
        return str(exc)
    return None


def test_overlaps_beyond_a_thousandth_of_the_smaller_radius_are_refused():
    # touching, and overlapping by 5e-4 R: exported beds overlap by nanometres
    assert overlap_error([[0, 0, 0], [2 * R, 0, 0], [4 * R - 5e-4 * R, 0, 0]], [R, R, R]) is None
    err = overlap_error([[0, 0, 0], [2 * R, 0, 0], [4 * R - 2e-3 * R, 0, 0]], [R, R, R])
    assert err is not None and "lines 3 and 4" in err and "0.002 of the smaller radius" in err
    # the half-overlapping balls that once ran to a closure of -135
    err = overlap_error([[0, 0, 0], [R, 0, 0]], [R, R])
    assert "lines 2 and 3 overlap by 1 of the smaller radius" in err
    # polydisperse: the smaller radius is the measure, and a big ball among tiny ones is found
    assert "overlap by 0.5" in overlap_error([[0, 0, 0], [1.05 * R, 0, 0]], [R, 0.1 * R])
    assert overlap_error([[0, 0, 0], [1.1 * R, 0, 0]], [R, 0.1 * R]) is None
    grid = np.stack(np.meshgrid(*[np.arange(20) * 2.2e-6] * 3), -1).reshape(-1, 3) + 3 * R
    tiny = np.full(len(grid), 1e-6)
    assert overlap_error(np.vstack([grid, [0, 0, 0]]), np.r_[tiny, R]) is None
    assert "overlap by" in overlap_error(np.vstack([grid, [3 * R, 3 * R, 3 * R]]), np.r_[tiny, R])


def test_overlap_search_is_bounded_on_coincident_balls():
    # a broken export of 50 000 copies of one ball: a k-d tree nearest-neighbour search
    # takes O(N^2) on it (minutes); the cell sort answers in well under a second
    n = 50_000
    assert "overlap by 2 of the smaller radius" in overlap_error(np.zeros((n, 3)), np.full(n, R))


def test_overlap_check_refuses_coordinates_float64_cannot_resolve():
    assert "cannot resolve" in overlap_error([[0, 0, 1e300], [0, 0, 0]], [R, R])


# ---------------------------------------------------------------- settled-bed cache
def small_model(n=20, scale=0.01):
    fr = Friction(0.92, 0.3, 0.01)
    return build_model(np.full(n, R), STEEL, PMMA, fr, fr, Container(4e-3, 0.02, False), Drive(0.0, 0.0),
                       0.2 * rayleigh_time(R, STEEL, scale), stiffness_scale=scale)


def test_bed_key_includes_settle_tolerance_and_time():
    m = small_model()
    keys = {bed_key(m, 1, tolerance=1e-5, max_time=0.5), bed_key(m, 1, tolerance=1e-5, max_time=1e-3),
            bed_key(m, 1, tolerance=1e-4, max_time=0.5), bed_key(m, 2, tolerance=1e-5, max_time=0.5)}
    assert len(keys) == 4
    assert bed_key(m, 1, tolerance=1e-5, max_time=0.5) == bed_key(small_model(), 1, tolerance=1e-5, max_time=0.5)


def test_bed_key_includes_the_air_drag_which_moves_the_settling_balls():
    """A bed settled in a viscous gas is another bed (a run with drag put its bed under the key of
    drag-off runs, which then started from it); with the drag off the key is the old one."""
    from dataclasses import replace

    m = small_model()
    key = lambda model: bed_key(model, 1, tolerance=1e-5, max_time=0.5)
    viscous = replace(m, air_drag="di_felice", air_viscosity=1e-4)
    keys = {key(m), key(viscous), key(replace(viscous, air_viscosity=2e-4)), key(replace(viscous, air_drag="ergun"))}
    assert len(keys) == 4
    assert key(replace(m, air_viscosity=1e-4)) == key(m)  # drag off: the gas does not matter
    x_dry, _ = settled_bed(m, 1, cache_dir=None, max_time=2e-3)
    x_wet, _ = settled_bed(viscous, 1, cache_dir=None, max_time=2e-3)
    assert not np.array_equal(x_dry, x_wet)


def test_a_bed_stopped_before_rest_is_neither_stored_nor_reused(tmp_path):
    """Settled for 1 ms the bed is not quiescent: the run that made it gets it (its report
    says so) but the cache stays empty, and a default settle does its own, which is stored
    and then reused. (A 1 ms bed reused by a default run was 3.3 % off in input power.)"""
    m = small_model()
    x_short, short = settled_bed(m, 1, cache_dir=tmp_path, max_time=1e-3)
    assert short["quiescent"] is False and short["cached"] is None
    assert list(tmp_path.iterdir()) == []
    x_full, full = settled_bed(m, 1, cache_dir=tmp_path)
    assert full["quiescent"] is True and full["cached"] is None  # settled anew, not the 1 ms bed
    assert full["soft"]["time"] > 10 * short["soft"]["time"]
    assert not np.array_equal(x_full, x_short)
    stored = list(tmp_path.glob("*.npz"))
    assert len(stored) == 1
    x_again, again = settled_bed(m, 1, cache_dir=tmp_path)
    assert again["cached"] == str(stored[0])
    np.testing.assert_array_equal(x_again, x_full)
