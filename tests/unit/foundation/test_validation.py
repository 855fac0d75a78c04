"""The duplicate check compares exact coordinates, names all but the lowest index of each group, and is not
fooled by particles that share a Z-order key without coinciding."""
import numpy as np
import pytest

from dtfehydro.morton import curve_keys
from dtfehydro.validation import check_duplicates


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_duplicates_are_named_by_all_but_the_lowest_index(dim):
    x = np.random.default_rng(dim).random((2000, dim))
    x[500] = x[3]
    x[700] = x[3]
    x[10] = x[1999]
    with pytest.raises(ValueError, match=r"3 particle\(s\) \(first indices: 500, 700, 1999\)"):
        check_duplicates(x)


def test_particles_sharing_a_key_but_not_a_position_pass():
    x = np.random.default_rng(0).random((1000, 3))
    x[1:4] = x[0]
    for k in range(1, 4):  # one ulp apart: below the key's resolution, so the same key
        x[k, k - 1] = np.nextafter(x[0, k - 1], 2.0)
    assert len(set(curve_keys(x)[:4])) == 1
    check_duplicates(x)
    x[999] = x[2]
    with pytest.raises(ValueError, match=r"1 particle\(s\) \(first indices: 999\)"):
        check_duplicates(x)
