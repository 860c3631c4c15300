"""``smartcup search``: JSON schema, the anchor cell, determinism, plots, errors."""

from __future__ import annotations

import json

import pytest

CELL_KEYS = {"method", "controller", "trials", "infeasible", "sealed", "seal_rate",
             "steps_median", "steps_p90", "path_mm_median", "failures", "cup", "step_mm",
             "start_sealed", "sealed_unsealed_start", "seal_rate_unsealed_start"}
#: The keys the golden files hold: a cell's counts and statistics (cup, step length and
#: the start-sealed counts are checked apart).
GOLDEN_CELL_KEYS = CELL_KEYS - {"cup", "step_mm", "start_sealed", "sealed_unsealed_start",
                             "seal_rate_unsealed_start"}


def test_json_schema_and_the_anchor_cell(run_cli, tmp_path):
    out = tmp_path / "s.json"
    code, stdout, _err = run_cli("search", "--world", "edge", "--method", "mlp",
                                 "--controller", "probe", "--trials", "6", "--steps", "40",
                                 "--seed", "5", "--json", out)
    assert code == 0
    doc = json.loads(out.read_text())
    assert set(doc) == {"world", "radius_mm", "steps_limit", "seed", "cells", "cup",
                        "step_cap_mm"}
    assert (doc["world"], doc["radius_mm"], doc["steps_limit"], doc["seed"], doc["cup"],
            doc["step_cap_mm"]) == ("edge", 5.0, 40, 5, "0", None)
    pairs = [(c["method"], c["controller"]) for c in doc["cells"]]
    assert pairs == [("eq1", "plain"), ("eq1", "probe"), ("mlp", "plain"), ("mlp", "probe")]
    steps = {"plain": 0.5, "probe": 1.0}
    for c in doc["cells"]:
        assert set(c) == CELL_KEYS
        assert c["step_mm"] == steps[c["controller"]] and c["cup"] == "0"
        assert c["start_sealed"] == 0  # an edge start always leaves a lip exposed
        assert c["sealed_unsealed_start"] == c["sealed"]
        assert c["trials"] == 6 and c["infeasible"] == 0
        assert c["seal_rate"] == pytest.approx(c["sealed"] / 6)
        fails = sum(c["failures"].values())
        assert c["sealed"] + fails == 6
        if c["sealed"]:
            assert 0 <= c["steps_median"] <= c["steps_p90"] <= 40
    assert "eq1" in stdout and "plain" in stdout


def test_same_seed_same_json_other_seed_differs(run_cli, tmp_path):
    a, b, c = tmp_path / "a.json", tmp_path / "b.json", tmp_path / "c.json"
    args = ("search", "--world", "lab", "--controller", "plain,adaptive", "--trials", "5",
            "--steps", "30")
    assert run_cli(*args, "--seed", "1", "--json", a)[0] == 0
    assert run_cli(*args, "--seed", "1", "--json", b)[0] == 0
    assert run_cli(*args, "--seed", "2", "--json", c)[0] == 0
    assert a.read_bytes() == b.read_bytes()
    assert json.loads(a.read_text())["cells"] != json.loads(c.read_text())["cells"]


@pytest.mark.parametrize("golden,args", [
    ("search_lab_seed3.json", ("--world", "lab", "--controller",
                               "plain,momentum,yaw,yaw_momentum,adaptive,probe,trek",
                               "--trials", "8", "--steps", "60", "--seed", "3")),
    ("search_edge_ideal_seed5.json", ("--world", "edge", "--method", "eq1", "--controller",
                                      "plain,probe", "--cup", "ideal", "--trials", "6",
                                      "--steps", "40", "--seed", "5")),
])
def test_default_runs_equal_their_golden_files(run_cli, tmp_path, repo_root, golden, args):
    """Runs without --step-mm: with the cup, the step length and the start-sealed counts
    taken out, the JSON equals the golden file byte for byte. The MLP cells run the model
    the files were recorded with (golden/search_model.json, a search-task model kept as
    test data), so they pin the runner, not the shipped default."""
    out = tmp_path / "s.json"
    model = repo_root / "tests" / "search" / "golden" / "search_model.json"
    assert run_cli("search", *args, "--model", model, "--json", out)[0] == 0
    doc = json.loads(out.read_text())
    assert (doc.pop("cup"), doc.pop("step_cap_mm")) == (
        "ideal" if "ideal" in args else "0", None)
    assert {c["cup"] for c in doc["cells"]} == {"ideal" if "ideal" in args else "0"}
    doc["cells"] = [{k: v for k, v in c.items() if k in GOLDEN_CELL_KEYS} for c in doc["cells"]]
    want = (repo_root / "tests" / "search" / "golden" / golden).read_bytes()
    assert (json.dumps(doc, indent=2) + "\n").encode() == want


def test_start_sealed_trials_are_counted_apart():
    """Three trials on a plate: one starts sealed (the cup inside it), two with a lip
    exposed; the counts and both rates follow from those trials."""
    import numpy as np
    from shapely.geometry import Polygon

    from smartcup.search.methods import make_sources
    from smartcup.search.runner import Cell, TrialSetup, run_trial
    from smartcup.search.worlds import World

    plate = Polygon([(0, -100), (100, -100), (100, 100), (0, 100)])
    starts = [(20.0, 0.0), (2.0, 0.0), (-1.0, 5.0)]
    seeds = np.random.SeedSequence(7).spawn(3)
    (src,) = make_sources(["eq1"], None)
    res = [run_trial(TrialSetup(World(plate, xy, 0.0, 5.0, "file"), *sd.spawn(2), k),
                     src, "plain", {}, 40)
           for k, (xy, sd) in enumerate(zip(starts, seeds, strict=True))]
    assert [r.start_sealed for r in res] == [True, False, False]
    assert res[0].sealed and res[0].steps == 0
    s = Cell("eq1", "plain", res, 0.5).summary()
    moved = [r for r in res[1:] if r.sealed]
    assert (s["start_sealed"], s["sealed"], s["sealed_unsealed_start"]) == (
        1, 1 + len(moved), len(moved))
    assert s["seal_rate_unsealed_start"] == round(len(moved) / 2, 6)
    assert s["seal_rate"] == round((1 + len(moved)) / 3, 6)


def test_step_cap_bounds_every_move_and_is_reported(run_cli, tmp_path):
    out = tmp_path / "s.json"
    code, stdout, _ = run_cli("search", "--world", "lab", "--method", "eq1",
                              "--controller", "momentum,trek", "--trials", "3", "--steps",
                              "30", "--step-mm", "0.5", "--json", out)
    assert code == 0
    doc = json.loads(out.read_text())
    assert doc["step_cap_mm"] == 0.5
    assert [c["step_mm"] for c in doc["cells"]] == [0.5, 0.5, 0.5]
    assert "steps capped at 0.5 mm" in stdout


def test_infeasible_trials_are_counted_apart(run_cli, tmp_path):
    w = tmp_path / "strip.wkt"
    w.write_text("POLYGON ((0 0, 8 0, 8 60, 0 60, 0 0))\n")
    out = tmp_path / "s.json"
    assert run_cli("search", "--world", w, "--method", "eq1", "--controller", "plain",
                   "--trials", "3", "--json", out)[0] == 0
    (cell,) = json.loads(out.read_text())["cells"]
    assert (cell["infeasible"], cell["sealed"], cell["seal_rate"]) == (3, 0, None)
    assert cell["steps_median"] is None and cell["failures"] == {}


def test_controller_help_lists_every_parameter(run_cli):
    from smartcup.search.controllers import CONTROLLERS

    code, out, _ = run_cli("search", "--controller", "help")
    assert code == 0
    for name, cls in CONTROLLERS.items():
        assert out.count(f"{name}: ") >= 1
        for p, _d, _h in cls.params():
            assert f"--{name.replace('_', '-')}-{p.replace('_', '-')} " in out


def test_controller_parameters_on_the_command_line(run_cli, tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    base = ("search", "--world", "edge", "--method", "eq1", "--controller", "plain",
            "--trials", "4")
    assert run_cli(*base, "--json", a)[0] == 0
    assert run_cli(*base, "--plain-step-mm", "1.0", "--json", b)[0] == 0
    sa = json.loads(a.read_text())["cells"][0]
    sb = json.loads(b.read_text())["cells"][0]
    assert sb["path_mm_median"] is not None and sa != sb


def test_plot_writes_the_grid_and_the_box_plots(run_cli, tmp_path):
    png = tmp_path / "fig" / "t.png"
    assert run_cli("search", "--world", "edge", "--trials", "2", "--steps", "20",
                   "--plot", png)[0] == 0
    for p in (png, tmp_path / "fig" / "t_box.png"):
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("args,msg", [
    (("--method", "eq2"), "unknown method 'eq2'"),
    (("--controller", "fast"), "unknown controller 'fast'"),
    (("--trials", "0"), "--trials must be >= 1"),
    (("--steps", "0"), "--steps must be >= 1"),
    (("--radius-mm", "-1"), "--radius-mm"),
    (("--step-mm", "0"), "--step-mm must be a number > 0"),
    (("--step-mm", "nan"), "--step-mm must be a number > 0"),
    (("--method", "device"), "needs --board B or --port URL"),
    (("--board", "emu-arm"), "device methods only"),
    (("--momentum-damping", "0.5"), "controller momentum is not run"),
    (("--world", "no/such/file.wkt"), "world file not found"),
    (("--model", "no/such/model.json"), "no/such/model.json"),
])
def test_errors_are_one_line(run_cli, args, msg):
    code, _out, err = run_cli("search", "--trials", "1", *args)
    assert code == 2
    assert err.startswith("smartcup: error: ") and err.count("\n") == 1, err
    assert msg in err
