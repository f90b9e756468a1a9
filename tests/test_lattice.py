"""Lattice indexing and the thesis move set."""

from __future__ import annotations

import numpy as np
import pytest

from sim.core.lattice import MOVES_26, THESIS_MOVES, Lattice, Move


def test_thesis_d4_is_31_cubed():
    lat = Lattice.over((3.0, 3.0, 3.0), 0.1)
    assert lat.shape == (31, 31, 31) and lat.size == 31**3


def test_index_position_round_trip():
    lat = Lattice.over((3.0, 2.0, 1.0), 0.5)
    idx = np.argwhere(np.ones(lat.shape, bool))
    np.testing.assert_array_equal(lat.index(lat.position(idx)), idx)
    np.testing.assert_allclose(lat.positions()[6, 4, 2], (3.0, 2.0, 1.0))


@pytest.mark.parametrize("delta", [0.7, 0.0, -0.1])
def test_bad_delta_is_refused(delta):
    with pytest.raises(ValueError, match="delta"):
        Lattice.over((3.0, 3.0, 3.0), delta)


def test_outside_position_is_refused():
    with pytest.raises(ValueError, match="outside"):
        Lattice.over((1.0, 1.0, 1.0), 0.5).index((1.3, 0.0, 0.0))


def test_moves_follow_the_thesis_table():
    assert THESIS_MOVES[Move.UP].tolist() == [0, 0, 1]
    assert THESIS_MOVES[Move.FORWARD].tolist() == [1, 0, 0]
    assert (THESIS_MOVES[0::2] == -THESIS_MOVES[1::2]).all()  # each move has its reverse next
    assert len({tuple(m) for m in MOVES_26}) == 26 and not (MOVES_26 == 0).all(axis=1).any()
