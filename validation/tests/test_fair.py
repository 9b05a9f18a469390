"""Unit tests of the fair-validation pieces: argument parsing, floor thirds, the peers'
calibration, the mode flags, the targets and the Pareto front (no glossy binary needed)."""

import math

import numpy as np
import pytest

from glossy_validation import calibration, cli, compare, modes, pareto, run


# --- argument parsing ------------------------------------------------------------------------

def test_negative_coordinates_need_no_equals_sign(tmp_path):
    a = cli.parse(["--glossy", "g", "--eye", "-2.1,1.2,-2.5", "--target", "-0.5,-1,3"])
    assert a.eye == "-2.1,1.2,-2.5"
    assert a.target == "-0.5,-1,3"
    # The `=` form still works, and so do positive values.
    b = cli.parse(["--glossy", "g", "--eye=-2.1,1.2,-2.5", "--target", "1,2,3"])
    assert b.eye == "-2.1,1.2,-2.5" and b.target == "1,2,3"
    # Exponents and a leading minus on the first coordinate only.
    c = cli.parse(["--eye", "-1e-3,0,0", "--target", "0,0,-1", "--glossy", "g"])
    assert c.eye == "-0.001,0,0"


def test_join_coordinate_values_leaves_other_arguments_alone():
    argv = ["--quick", "--eye", "-1,2,3", "--out", "-x", "--target", "4,-5,6"]
    assert cli.join_coordinate_values(argv) == ["--quick", "--eye=-1,2,3", "--out", "-x", "--target=4,-5,6"]
    # A following option is not swallowed as a value.
    assert cli.join_coordinate_values(["--eye", "--quick"]) == ["--eye", "--quick"]


@pytest.mark.parametrize("argv", [
    ["--eye", "-1,2", "--target", "0,0,0"],          # two coordinates
    ["--eye", "a,b,c", "--target", "0,0,0"],         # not numbers
    ["--eye", "-1,2,3"],                             # --eye without --target
    ["--eye", "nan,0,0", "--target", "0,0,0"],       # not finite
])
def test_bad_coordinates_are_refused(argv, capsys):
    with pytest.raises(SystemExit) as e:
        cli.parse(["--glossy", "g", *argv])
    assert e.value.code == 2


def test_scene_must_be_an_existing_gltf(tmp_path):
    with pytest.raises(SystemExit):
        cli.parse(["--glossy", "g", "--scene", str(tmp_path / "missing.glb")])
    (tmp_path / "a.obj").write_text("")
    with pytest.raises(SystemExit):
        cli.parse(["--glossy", "g", "--scene", str(tmp_path / "a.obj")])
    (tmp_path / "a.glb").write_bytes(b"glTF")
    a = cli.parse(["--glossy", "g", "--scene", str(tmp_path / "a.glb"), "--eye", "-1,1,-1", "--target", "0,0,0"])
    assert a.scene == tmp_path / "a.glb"
    vs = run.views_of(a, run.quick_config())
    assert [v.name for v in vs] == ["paper", "a:default", "a:custom"]
    assert vs[1].flags() == ["--scene", str(tmp_path / "a.glb"), "--view", "default"]
    assert vs[2].flags()[-4:] == ["--eye", "-1,1,-1", "--target", "0,0,0"]
    assert vs[0].flags() == ["--view", "paper"]


def test_pareto_defaults_on_for_the_full_run_only():
    assert cli.parse(["--glossy", "g"]).pareto is None
    assert cli.parse(["--glossy", "g", "--no-pareto"]).pareto is False
    assert cli.parse(["--glossy", "g", "--quick", "--pareto"]).pareto is True


def test_run_grids():
    q, f = run.quick_config(), run.full_config()
    assert q.views == ["paper", "aisle"] and q.ggx_alphas == [0.0, 0.05, 0.2]
    assert f.views == ["paper", "overview", "aisle", "low", "back"]
    assert f.ggx_alphas == [0.0, 0.02, 0.05, 0.1, 0.2, 0.3]
    assert 0.0 in q.peer_alpha_deg_grid and 0.0 in f.peer_alpha_deg_grid


# --- floor thirds ----------------------------------------------------------------------------

def test_row_thirds_split_the_masks_row_span():
    mask = np.zeros((12, 4), dtype=bool)
    mask[3:12, 1:3] = True          # rows 3..11: nine rows, three per third
    bands = compare.row_thirds(mask)
    assert len(bands) == 3
    assert [np.flatnonzero(b.any(axis=1)).tolist() for b in bands] == [[3, 4, 5], [6, 7, 8], [9, 10, 11]]
    assert sum(b.sum() for b in bands) == mask.sum()
    # Rows without floor inside the span stay in their band; uneven spans give the first bands more.
    m2 = np.zeros((10, 2), dtype=bool)
    m2[[0, 4, 6], 0] = True        # span 0..6: bands 0-2, 3-4, 5-6
    assert [int(b.sum()) for b in compare.row_thirds(m2)] == [1, 1, 1]
    with pytest.raises(ValueError):
        compare.row_thirds(np.zeros((3, 3), dtype=bool))


def test_luminance_ratio_thirds():
    mask = np.ones((6, 2), dtype=bool)
    ref = np.full((6, 2, 3), 0.5, dtype=np.float32)
    ours = ref.copy()
    ours[4:] = 1.0                  # the bottom third brighter
    th = compare.luminance_ratio_thirds(ours, ref, mask)
    assert th[0] == pytest.approx(1.0) and th[1] == pytest.approx(1.0)
    assert th[2] == pytest.approx(1.0 / 0.21404, rel=1e-3)
    whole = compare.luminance_ratio(ours, ref, mask)
    assert whole == pytest.approx((4 * 0.21404 + 2 * 1.0) / 6 / 0.21404, rel=1e-3)
    # A black reference has no ratio.
    assert compare.luminance_ratio(ours, np.zeros_like(ref), mask) is None


# --- peer calibration ------------------------------------------------------------------------

def test_selection_takes_the_lowest_flip_then_the_smaller_blur_then_fresnel_on():
    g = calibration.GridPoint
    pts = [g(0.0, True, 0.3), g(2.0, True, 0.1), g(4.0, True, 0.2), g(2.0, False, 0.5)]
    assert calibration.select(pts) == g(2.0, True, 0.1)
    tie = [g(4.0, True, 0.1), g(1.0, False, 0.1), g(1.0, True, 0.1)]
    assert calibration.select(tie) == g(1.0, True, 0.1)
    with pytest.raises(ValueError):
        calibration.select([])


def test_peer_table_is_used_as_is_and_interpolates_in_tan():
    g = calibration.GridPoint
    t = calibration.PeerTable("accum-16", {0.0: g(0.0, True, 0.03), 0.1: g(4.0, True, 0.2), 0.2: g(8.0, False, 0.3)})
    assert t.params(0.1) == {"alpha_deg": 4.0, "fresnel": True}
    assert t.params(0.5) == {"alpha_deg": 8.0, "fresnel": False}
    mid = t.params(0.15)
    want = math.degrees(math.atan((math.tan(math.radians(4)) + math.tan(math.radians(8))) / 2))
    assert mid["alpha_deg"] == pytest.approx(want)


def test_fit_tan_recovers_a_power_law():
    s, q = 0.07, 0.8
    best = {a: math.degrees(math.atan(s * (a / 0.05) ** q)) for a in (0.02, 0.05, 0.1, 0.3)}
    best[0.0] = 0.0
    f = calibration.fit_tan(best)
    assert f["s"] == pytest.approx(s) and f["q"] == pytest.approx(q)
    assert calibration.fit_tan({0.0: 0.0, 0.05: 0.0}) is None


# --- mode flags ------------------------------------------------------------------------------

NEW_HELP = """--mode <MODE>  [possible values: none, mirror, mirror-fresnel, glossy, gauss-fullres, kawase-depth, accum-16]
--model <MODEL>  [default: ggx] [possible values: ggx, paper]
--roughness <A> --reflection-scale <S>"""
OLD_HELP = """--mode <MODE>  [possible values: none, mirror, glossy, gauss-fullres, kawase-depth, accum-16]
--reflection-scale <S>"""


def test_capabilities_from_help():
    new = modes.Capabilities.from_help(NEW_HELP, "glossy-64, ggx, mirror-fresnel, accum-16, mirror")
    assert new.has_model and modes.GGX in new.modes and modes.MIRROR_FRESNEL in new.modes
    assert set(modes.PEER_MODES) <= new.modes
    assert {"ggx", "mirror-fresnel", "mirror", "glossy-64", "accum-16"} == set(new.bench_modes)
    old = modes.Capabilities.from_help(OLD_HELP)
    assert not old.has_model and modes.GGX not in old.modes and modes.MIRROR_FRESNEL not in old.modes
    assert "mirror" in old.modes and "glossy-128" in old.modes


def test_flags_of_each_mode():
    new = modes.Capabilities.from_help(NEW_HELP)
    old = modes.Capabilities.from_help(OLD_HELP)
    assert modes.flags("ggx", {"roughness": 0.05, "ior": 1.5}, new) == [
        "--mode", "glossy", "--model", "ggx", "--roughness", "0.05", "--ior", "1.5"]
    assert modes.flags("glossy-128", {"alpha_deg": 2.86, "fade_rate": 8.2}, new) == [
        "--mode", "glossy", "--model", "paper", "--attenuation", "planes", "--planes", "128",
        "--alpha-deg", "2.86", "--fade-rate", "8.2"]
    assert modes.flags("glossy-analytic", {"alpha_deg": 1, "fade_rate": 0}, old)[:3] == [
        "--mode", "glossy", "--attenuation"]
    assert modes.flags("kawase-depth", {"alpha_deg": 3.0, "fresnel": False}, new) == [
        "--mode", "kawase-depth", "--alpha-deg", "3", "--fresnel", "off"]
    assert modes.flags("mirror", {}, new) == ["--mode", "mirror"]
    assert modes.bench_flags("glossy-64", {"alpha_deg": 1, "fade_rate": 2, "reflection_scale": 0.5}, new) == {
        "--alpha-deg": "1", "--fade-rate": "2", "--reflection-scale": "0.5"}
    assert modes.flags("accum-16", {"alpha_deg": 3.0, "fresnel": True}, new) == ["--mode", "accum-16", "--alpha-deg", "3"]
    with pytest.raises(ValueError):
        modes.flags("nope", {}, new)
    assert modes.params_key({"alpha_deg": 2.0, "fresnel": True}) != modes.params_key({"alpha_deg": 2.0, "fresnel": False})


# --- targets ---------------------------------------------------------------------------------

def case(view, a, mode, flip, thirds=(1.0, 1.0, 1.0)):
    return {"view": view, "ggx_alpha": a, "mode": mode, "flip_floor": flip,
            "floor_luminance_ratio": float(np.mean(thirds)), "floor_luminance_ratio_thirds": list(thirds)}


def test_targets_are_measured_per_case():
    noise = {"flip_floor": 0.04}
    cases = [
        case("paper", 0.0, "ggx", 0.03), case("paper", 0.0, "accum-16", 0.035), case("paper", 0.0, "mirror", 0.8),
        case("low", 0.1, "ggx", 0.09, (1.02, 0.97, 1.08)), case("low", 0.1, "gauss-fullres", 0.08),
        case("low", 0.1, "mirror", 0.9),
    ]
    t = run.evaluate_targets(cases, noise)
    fid = t["ggx_fidelity"]
    assert fid["measured"] and not fid["met"] and fid["missed"] == 1
    low = next(r for r in fid["rows"] if r["view"] == "low")
    assert low["excess"] == pytest.approx(0.09 - 0.07)
    vp = t["ggx_vs_calibrated_peers"]
    assert [r["met"] for r in vp["rows"]] == [True, False]
    assert vp["rows"][1]["best_peer_mode"] == "gauss-fullres" and vp["rows"][1]["margin"] == pytest.approx(0.01)
    en = t["ggx_energy_thirds"]
    assert [r["met"] for r in en["rows"]] == [True, False]
    assert en["rows"][1]["worst_deviation"] == pytest.approx(0.08)
    # Without ggx the targets say so instead of passing.
    t2 = run.evaluate_targets([c for c in cases if c["mode"] != "ggx"], noise)
    assert t2["ggx_fidelity"]["measured"] is False and t2["ggx_fidelity"]["met"] is None


# --- Pareto front ----------------------------------------------------------------------------

def test_pareto_front():
    P = pareto.Point
    pts = [P("mirror", "mirror", "", 10, 0.9), P("mf", "mirror-fresnel", "", 11, 0.2),
           P("g64", "glossy-64", "", 8, 0.15), P("g128", "glossy-128", "", 9, 0.15),
           P("ggx", "ggx", "", 12, 0.05), P("slow", "accum-16", "", 30, 0.06), P("same", "x", "", 12, 0.05)]
    fr = pareto.front(pts)
    assert [p.label for p in fr] == ["g64", "ggx", "same"]
    assert not pts[0].on_front and not pts[3].on_front and not pts[5].on_front
    csv = pareto.to_csv(pts)
    assert csv.splitlines()[0] == ",".join(pareto.COLUMNS) and len(csv.splitlines()) == 8
    md = pareto.to_markdown(pts, [0.05, 0.1], "1280x1024", "llvmpipe")
    assert "| g64 | 8.0 |" in md


def test_pareto_plot_writes_a_png(tmp_path):
    pytest.importorskip("matplotlib")
    P = pareto.Point
    pts = [P("a", "ggx", "", 10, 0.1), P("b", "mirror", "", 5, 0.8)]
    pareto.front(pts)
    pareto.plot(pts, tmp_path / "p.png", "test")
    assert (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"


def test_bench_groups_share_runs_only_where_no_mode_sees_another_value():
    caps = modes.Capabilities.from_help(NEW_HELP + " --metallic")
    a = 0.05
    items = [
        ("mirror", "mirror", modes.bench_flags("mirror", {}, caps)),
        ("mirror-fresnel", "mf", modes.bench_flags("mirror-fresnel", {"ior": 1.5}, caps)),
        ("ggx", "ggx", modes.bench_flags("ggx", {"roughness": a, "ior": 1.5}, caps)),
        ("glossy-64", "g64", modes.bench_flags("glossy-64", {"alpha_deg": 2.86, "fade_rate": 8}, caps)),
        ("glossy-128", "g128", modes.bench_flags("glossy-128", {"alpha_deg": 2.86, "fade_rate": 8}, caps)),
        ("gauss-fullres", "gauss", modes.bench_flags("gauss-fullres", {"alpha_deg": 4.0, "fresnel": True}, caps)),
        ("accum-16", "accum", modes.bench_flags("accum-16", {"alpha_deg": 2.86, "fresnel": False}, caps)),
        ("kawase-depth", "kawase", modes.bench_flags("kawase-depth", {"alpha_deg": 2.86, "fresnel": True}, caps)),
        ("ggx", "ggx scale 1", modes.bench_flags("ggx", {"roughness": a, "ior": 1.5, "reflection_scale": 1.0}, caps)),
    ]
    groups = modes.merge_bench_groups(items)
    members = [m for _, m in groups]
    # mirror, mirror-fresnel, ggx and the paper's modes share one run; kawase-depth's blur equals
    # the paper's alpha_deg and its Fresnel is on, so it joins too; gauss (another blur) cannot.
    assert members[0] == ["mirror", "mf", "ggx", "g64", "g128", "kawase"]
    assert ["gauss", "ggx scale 1"] in members      # no shared sensitive flag differs
    assert ["accum"] in members                    # Fresnel off would switch it off for the paper's modes
    flags0 = groups[0][0]
    assert flags0["--roughness"] == "0.05" and flags0["--alpha-deg"] == "2.86" and "--fresnel" not in flags0


def test_frame_times_are_normalised_by_the_mirror_of_their_bench_run():
    # Two bench runs, the second on a machine twice as loaded: the mirror took 2x as long.
    a = [{"run": 0, "ggx_alpha": 0.05, "frame_ms": 15.0, "mirror_ms": 10.0}]
    b = [{"run": 1, "ggx_alpha": 0.05, "frame_ms": 24.0, "mirror_ms": 20.0}]
    m = pareto.mirror_median([a, b, a])
    assert m == 15.0
    pa, pb = pareto.from_bench("a", "ggx", "", 0.1, 2, a, m), pareto.from_bench("b", "accum-16", "", 0.2, 2, b, m)
    assert pa.ratio_to_mirror == 1.5 and pa.frame_ms == 22.5 and pa.frame_ms_raw == 15.0
    assert pb.ratio_to_mirror == 1.2 and pb.frame_ms == pytest.approx(18.0)
