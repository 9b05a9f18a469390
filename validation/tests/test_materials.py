"""The textured floor's reference: the mask of a two-valued roughness texture."""

import numpy as np
import pytest

from glossy_validation.materials import two_levels


def test_two_levels_give_the_values_and_the_mask_of_the_larger():
    green = np.array([[38, 38, 179], [179, 38, 38]]) / 255.0
    low, high, mask = two_levels(green)
    assert (low, high) == (38 / 255.0, 179 / 255.0)
    assert mask.tolist() == [[0, 0, 1], [1, 0, 0]]


@pytest.mark.parametrize("values", [[10], [10, 20, 30]])
def test_other_counts_are_refused(values):
    green = np.array([values]) / 255.0
    with pytest.raises(ValueError, match="exactly two"):
        two_levels(green)
