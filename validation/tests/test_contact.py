"""The contact band (glossy_validation.contact): the cut of a standing wall is its base, its
contact pixels lie where the camera projects that base, and the band is the floor beside and
above a contact line, never below it (where the object's own reflection hangs); CI's check
names a band beyond the bound either way."""

import numpy as np

from glossy_validation import contact, export

from test_validation import write_tiny_export


def test_the_cut_of_a_standing_wall_is_its_base(tmp_path):
    write_tiny_export(tmp_path / "e")
    tris = contact.read_ply_triangles(tmp_path / "e/meshes/001-wall.ply")
    assert tris.shape == (2, 3, 3)
    segs = contact.plane_cuts(tris, np.array([0.0, 1.0, 0.0]), 0.0, 0.02)
    assert segs.shape == (2, 2, 3)
    assert np.allclose(segs[:, :, 1], 0.02)
    assert np.allclose(segs[:, :, 2], -10.0)
    xs = segs[:, :, 0]
    assert np.isclose(xs.min(), -2.0) and np.isclose(xs.max(), 2.0, atol=0.02)


def test_contact_pixels_lie_on_the_projected_base(tmp_path):
    write_tiny_export(tmp_path / "e")
    e = export.load(tmp_path / "e")
    w, h = e.size
    img = contact.contact_pixels(e, (h, w))
    ys, xs = np.nonzero(img)
    height = contact.CONTACT_HEIGHT * 1.65
    ends, front = contact.project(e.camera, np.array([[-2.0, height, -10.0], [2.0, height, -10.0]]))
    assert front.all()
    # One row (the base is level and square to the view), spanning the base's columns.
    assert set(ys) == {int(np.floor(ends[0, 1]))}
    assert xs.min() == int(np.floor(ends[0, 0])) and xs.max() in (int(np.floor(ends[1, 0])) - 1,
                                                                  int(np.floor(ends[1, 0])))


def test_the_band_is_beside_and_above_a_contact_not_below_it():
    floor = np.ones((40, 40), dtype=bool)
    floor[:26, 18:23] = False  # a pillar standing on the floor, its base at row 25
    contacts = np.zeros_like(floor)
    contacts[25, 18:23] = True
    band = contact.band_mask(contacts, floor, 4)
    assert band[25, 16] and band[22, 14] and band[21, 26]  # beside, and beside and above
    assert not band[25, 17]  # touching the pillar: the reference's pixel filter mixes it in
    assert not band[27, 20] and not band[30, 19]  # below: the pillar's reflection
    assert not band[25, 12] and not band[20, 16]  # beyond the reach
    assert not band[20, 20]  # the pillar itself
    # A contact the floor does not touch (the hidden back of a base) makes no band.
    hidden = np.zeros_like(floor)
    hidden[10, 20] = True
    assert not contact.band_mask(hidden, floor, 4).any()


def test_band_ratio_compares_linear_light_in_the_band_only():
    band = np.zeros((8, 8), dtype=bool)
    band[2:4, 2:4] = True
    ref = np.full((8, 8, 3), 0.5, dtype=np.float32)
    ours = ref.copy()
    ours[~band] = 1.0  # outside the band: ignored
    assert np.isclose(contact.band_ratio(ours, ref, band), 1.0)
    assert contact.band_ratio(ours, ref, np.zeros_like(band)) is None


def test_a_far_base_above_does_not_take_a_near_base_s_band():
    floor = np.ones((60, 40), dtype=bool)
    floor[:46, 18:23] = False  # a near pillar, its base at row 45
    floor[:36, 12:16] = False  # a far one, its base at row 35, up the same columns as the band
    contacts = np.zeros_like(floor)
    contacts[45, 18:23] = True
    contacts[35, 12:16] = True
    band = contact.band_mask(contacts, floor, 4)
    assert band[44, 14]  # beside the near base, though 9 rows below the far one's
    assert not band[38, 13]  # in front of the far base (its reflection), beyond the near's reach


def test_the_check_names_a_band_beyond_the_bound_either_way():
    def report(band):
        return {"cases": [{"mode": "ggx", "ggx_alpha": 0.05, "view": "paper", "contact_band_ratio": band},
                          {"mode": "glossy-64", "ggx_alpha": 0.05, "view": "paper", "contact_band_ratio": 3.0},
                          {"mode": "ggx", "ggx_alpha": 0.2, "view": "paper", "contact_band_ratio": 3.0}]}
    assert contact.band_misses(report(1.2), [0.05]) == ([], 1)
    for band in (1.3, 0.75):
        found, n = contact.band_misses(report(band), [0.05])
        assert n == 1 and len(found) == 1 and "contact band" in found[0], found
    assert contact.band_misses(report(None), [0.05]) == ([], 0)
