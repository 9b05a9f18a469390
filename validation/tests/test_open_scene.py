"""The open-scene check (glossy_validation.open_scene) on reports it builds: it passes a met
case, and names a fidelity and an energy miss."""

from glossy_validation.open_scene import misses


def report(flip: float, thirds: list[float]) -> dict:
    return {
        "noise_floor": {"flip_floor": 0.04},
        "cases": [
            {"scene": "cathedral", "mode": "ggx", "ggx_alpha": 0.0, "view": "paper",
             "flip_floor": 0.9, "floor_luminance_ratio_thirds": [0.1, 0.1, 0.1]},
            {"scene": "Box.glb", "mode": "ggx", "ggx_alpha": 0.0, "view": "Box:default",
             "flip_floor": flip, "floor_luminance_ratio_thirds": thirds},
            {"scene": "Box.glb", "mode": "mirror", "ggx_alpha": 0.0, "view": "Box:default",
             "flip_floor": 0.9, "floor_luminance_ratio_thirds": [0.0, 0.0, 0.0]},
        ],
    }


def test_a_met_case_passes_and_other_modes_and_scenes_are_ignored():
    assert misses(report(0.05, [1.0, 0.97, 1.04]), [0.0]) == ([], 1)


def test_fidelity_and_energy_misses_are_named():
    found, n = misses(report(0.08, [1.0, 0.9, 1.0]), [0.0])
    assert n == 1
    assert len(found) == 2
    assert "floor FLIP 0.0800" in found[0]
    assert "0.900" in found[1]


def test_no_case_at_the_alpha_is_counted_as_none():
    assert misses(report(0.05, [1.0, 1.0, 1.0]), [0.2]) == ([], 0)
