"""The search policy: features, file, float vs integer, the search cells."""

from __future__ import annotations

import json

import numpy as np
import pytest

from smartcup.fixedpoint.constants import NO_ANGLE
from smartcup.search.policy import (
    DIR_TABLE,
    HISTORY,
    N_FEATURES,
    History,
    dir_index,
    float_features,
    int_features,
    int_policy,
    int_predict_cdeg,
    load_policy,
    policy_from_dict,
    policy_to_dict,
    save_policy,
)


@pytest.fixture(scope="module")
def tiny_policy(tmp_path_factory):
    """A policy trained in a second: one oracle iteration of 12 rollouts, 8-8 hidden."""
    from smartcup.search.policy_train import TrainConfig, train_policy

    pol = train_policy(TrainConfig(iterations=2, trials=12, hidden=(8, 8), epochs=2))
    path = tmp_path_factory.mktemp("policy") / "tiny_policy.json"
    save_policy(pol, path)
    return pol, path


def test_direction_table_and_index():
    assert len(DIR_TABLE) == 16
    assert DIR_TABLE[0] == (10000, 0) and DIR_TABLE[4] == (0, 10000)
    assert DIR_TABLE[2] == (7071, 7071) and DIR_TABLE[1] == (9239, 3827)
    assert DIR_TABLE[8] == (-10000, 0) and DIR_TABLE[12] == (0, -10000)
    assert DIR_TABLE[10] == (-7071, -7071)
    # floor((cdeg + 1125) / 2250) mod 16: the boundaries
    assert [dir_index(c) for c in (0, 1124, 1125, 3374, 3375, 34874, 34875, 35999)] == \
        [0, 0, 1, 1, 2, 15, 0, 0]


def test_feature_builder_exact_values():
    h = History()
    g1 = np.array([-100, -200, -300, -400])
    h.push_reading(g1)
    f = int_features(h)
    assert f.shape == (N_FEATURES,) == (HISTORY * 4 + 2 * (HISTORY - 1),)
    # before the first command: the first reading repeats, every command is (0, 0)
    assert f.tolist() == [-100, -200, -300, -400] * 4 + [0] * 6
    h.push_command(9000)  # 90 deg -> k = 4 -> (0, 10000)
    g2 = np.array([-1, -2, -3, -4])
    h.push_reading(g2)
    h.push_command(NO_ANGLE)  # no command: (0, 0)
    h.push_reading(g2 * 10)
    h.push_command(4500)  # (7071, 7071)
    h.push_reading(g2 * 100)
    assert int_features(h).tolist() == [-100, -200, -300, -400, -1, -2, -3, -4,
                                        -10, -20, -30, -40, -100, -200, -300, -400,
                                        0, 10000, 0, 0, 7071, 7071]
    h.push_command(18000)  # (-10000, 0); the oldest reading and command drop out
    h.push_reading(g1)
    assert int_features(h).tolist() == [-1, -2, -3, -4, -10, -20, -30, -40,
                                        -100, -200, -300, -400, -100, -200, -300, -400,
                                        0, 0, 7071, 7071, -10000, 0]
    # the float features: the same readings as pushed, the command vectors / 100
    assert float_features(h)[-6:].tolist() == [0.0, 0.0, 70.71, 70.71, -100.0, 0.0]
    h.reset()
    h.push_reading(g2)
    assert int_features(h).tolist() == [-1, -2, -3, -4] * 4 + [0] * 6


def test_policy_file_round_trip_and_refusals(tiny_policy, tmp_path):
    pol, path = tiny_policy
    again = load_policy(path)
    assert policy_to_dict(again) == policy_to_dict(pol)
    out = tmp_path / "again.json"
    save_policy(again, out)
    assert out.read_bytes() == path.read_bytes()
    doc = json.loads(path.read_text())
    doc["features"]["history"] = 5
    with pytest.raises(Exception, match="invalid policy: features must be"):
        policy_from_dict(doc, "p.json")
    doc = json.loads(path.read_text())
    doc["layers"][0]["weight"][0][0] = float("nan")
    with pytest.raises(Exception, match=r"layers\[0\].weight"):
        policy_from_dict(doc, "p.json")


def test_float_and_integer_policy_agree(tiny_policy):
    """The integer policy (the direction model's quantiser and integer reference) against
    the float one on random histories: the angle error of an 8-8 int8 network on features
    of the training range is a few degrees (bound: 5 deg at the median, 2 % of the samples
    beyond 30 deg, where the head's vector is short)."""
    pol, _ = tiny_policy
    im = int_policy(pol)
    assert im.dims == (N_FEATURES, 8, 8, 2)
    rng = np.random.default_rng(7)
    n = 2000
    g = -rng.integers(0, 800_000, size=(n, HISTORY * 4))
    u = np.array([DIR_TABLE[k] for k in rng.integers(0, 16, size=n * (HISTORY - 1))])
    feats = np.concatenate([g, u.reshape(n, -1)], axis=1).astype(np.int64)
    c = int_predict_cdeg(pol, feats)
    f = feats.astype(float)
    f[:, :HISTORY * 4] /= 100.0
    f[:, HISTORY * 4:] /= 100.0
    d = pol.predict_deg(f)
    err = np.abs((c / 100.0 - d + 180.0) % 360.0 - 180.0)
    assert float(np.median(err)) < 5.0
    assert float(np.mean(err > 30.0)) < 0.02


def test_search_cells_run(run_cli, tiny_policy, tmp_path):
    _pol, path = tiny_policy
    out = tmp_path / "s.json"
    code, _out, _ = run_cli("search", "--world", "lab", "--method", "policy,policy_int",
                            "--controller", "follow", "--trials", "3", "--steps", "20",
                            "--policy", path, "--json", out)
    assert code == 0
    cells = json.loads(out.read_text())["cells"]
    assert [(c["method"], c["controller"]) for c in cells] == [
        ("eq1", "plain"), ("eq1", "follow"), ("policy", "plain"), ("policy", "follow"),
        ("policy_int", "plain"), ("policy_int", "follow")]
    assert {c["step_mm"] for c in cells if c["controller"] == "follow"} == {1.0}
    for c in cells:
        assert c["sealed"] + sum(c["failures"].values()) == 3 - c["infeasible"]
    code, _, _ = run_cli("search", "--world", "lab", "--method", "policy", "--controller",
                         "follow", "--trials", "2", "--steps", "10", "--step-mm", "0.5",
                         "--timing", "discrete", "--policy", path)
    assert code == 0


def test_policy_errors(run_cli, tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{}")
    code, _, err = run_cli("search", "--method", "policy", "--trials", "1", "--policy", bad)
    assert code == 2 and err.strip().startswith("smartcup: error:")
    assert "invalid policy" in err and "Traceback" not in err
    code, _, err = run_cli("search", "--method", "mlp", "--trials", "1", "--policy", bad)
    assert code == 2 and "--policy applies to the methods policy" in err
    code, _, err = run_cli("search", "--method", "policy_int", "--trials", "1",
                           "--chambers", "3")
    assert code == 2 and err.count("\n") == 1 and "reads 4 chambers" in err


def test_c_policy_equals_the_integer_reference(tiny_policy):
    """The policy header (the direction model's template, SC_MODEL_POLICY) built into the
    host C core: angle, trace and flags equal the Python integer reference bit for bit on
    random histories (features within and beyond the input stage's range), and the
    header's self-test passes."""
    from smartcup.codegen.render_policy import policy_header
    from smartcup.fixedpoint import reference as ref
    from smartcup.hil.ccore import load_core

    pol, _ = tiny_policy
    im = int_policy(pol)
    text = policy_header(pol)
    assert "#define SC_MODEL_POLICY 1" in text and "#define SC_MODEL_N_IN 22" in text
    assert text == policy_header(pol)  # deterministic
    core = load_core(im, header_text=text)
    assert (core.n_in, core.n_chambers) == (N_FEATURES, 4)
    assert core.selftest() == (0, 0xFF)
    rng = np.random.default_rng(11)
    n = 3000
    g = -rng.integers(0, 1_200_000, size=(n, HISTORY * 4))
    g[:50] = rng.integers(-(2**31), 2**31, size=(50, HISTORY * 4))  # saturating inputs
    u = np.array([DIR_TABLE[k] for k in rng.integers(0, 16, size=n * (HISTORY - 1))])
    u[::7] = 0  # no command yet
    feats = np.concatenate([g, u.reshape(n, -1)], axis=1).astype(np.int64)
    want, trace = ref.mlp_forward(im, feats, trace=True)
    assert np.array_equal(core.mlp_ref(feats), want)
    assert np.array_equal(core.trace(feats), trace)
    got, flags = core.predict_flags(feats)
    assert np.array_equal(got, want)
    assert np.array_equal(flags, ref.mlp_predict_flags(im, feats)[1])
    assert np.array_equal(int_predict_cdeg(pol, feats), want)


def test_policy_source_holds_its_command_between_steps(tiny_policy):
    """hold = 5 (continuous timing): the policy runs at readings 1, 6, 11, ... and its
    command holds in between; hold = 1 runs it at every reading."""
    from smartcup.search.physics import Reading
    from smartcup.search.policy import PolicySource

    pol, _ = tiny_policy
    rng = np.random.default_rng(3)
    tare = np.full(4, 101_325.0)
    reads = [Reading(tare - rng.uniform(0, 3000, 4), tare, np.zeros(4), False)
             for _ in range(11)]
    one = PolicySource("policy", pol, False, hold=1)
    one.begin(tare)
    every = [one.observe(r).mlp_deg for r in reads]
    five = PolicySource("policy", pol, False, hold=5)
    five.begin(tare)
    held = [five.observe(r).mlp_deg for r in reads]
    assert held[:5] == [every[0]] * 5
    assert len(five.hist.u) == 3 and five.hist.g[-1].tolist() == reads[10].gauge_pa.tolist()
    h = History()
    for k in (0, 5, 10):
        h.push_reading(reads[k].gauge_pa)
        d = float(pol.predict_deg(float_features(h)[None, :])[0])
        assert held[k] == d
        h.push_command(round(d * 100) % 36000)
    assert held[6:10] == [held[5]] * 4
    five.begin(tare)  # a new trial starts over: a fresh history
    h = History()
    h.push_reading(reads[3].gauge_pa)
    assert five.observe(reads[3]).mlp_deg == float(pol.predict_deg(float_features(h)[None, :])[0])
    assert len(five.hist.u) == 1


def test_policy_in_continuous_timing(run_cli, tiny_policy, tmp_path):
    _pol, path = tiny_policy
    out = tmp_path / "c.json"
    code, _, _ = run_cli("search", "--timing", "continuous", "--world", "lab", "--method",
                         "policy_int", "--controller", "greedy", "--trials", "2", "--seed", "4",
                         "--policy", path, "--json", out)
    assert code == 0
    doc = json.loads(out.read_text())
    assert [(c["method"], c["controller"]) for c in doc["cells"]] == [
        ("eq1", "greedy"), ("policy_int", "greedy")]


def test_the_committed_policy(run_cli):
    from smartcup.codegen.render_policy import policy_header
    from smartcup.search.policy import default_policy_path

    pol = load_policy(default_policy_path())
    assert list(pol.net.hidden) == [32, 32]
    t = pol.training
    assert (t["method"], t["iterations"], t["trials_per_iteration"], t["epochs"]) == (
        "dagger", 12, 800, 15)
    assert min(t["train_seeds"]) >= 1000  # disjoint from the benchmark seeds 0-3
    assert int_policy(pol).dims == (N_FEATURES, 32, 32, 2)  # the overflow proof passes
    assert "#define SC_MODEL_POLICY 1" in policy_header(pol)
    code, out, _ = run_cli("search", "--world", "lab", "--method", "policy", "--controller",
                           "follow", "--trials", "2", "--steps", "10")
    assert code == 0 and "policy" in out


def test_c_policy_under_the_sanitizers(tiny_policy, tmp_path):
    """The standalone vector program over the policy header under
    -fsanitize=undefined,address: every vector, the self-test and the model info match."""
    from smartcup.codegen.render_policy import policy_header
    from smartcup.hil.ccore import find_compiler, run_vectors_sanitized

    pol, _ = tiny_policy
    rng = np.random.default_rng(5)
    g = rng.integers(-(2**31), 2**31, size=(200, N_FEATURES))
    g[100:] //= 2000  # within the input stage's range
    build, run = run_vectors_sanitized(int_policy(pol), g, rng.integers(0, 3000, 200),
                                       tmp_path, find_compiler(), policy_header(pol))
    assert build.returncode == 0, build.stderr
    assert run is not None and run.returncode == 0, run.stderr


def test_train_policy_command(run_cli, tmp_path):
    code, _, err = run_cli("search", "--train-policy", tmp_path, "--trials", "2")
    assert code == 2 and "is a directory" in err and "Traceback" not in err
    code, _, err = run_cli("search", "--train-policy", tmp_path / "p.json", "--trials", "0")
    assert code == 2 and "--trials must be >= 1" in err
    out = tmp_path / "p.json"
    code, stdout, _ = run_cli("search", "--train-policy", out, "--trials", "2", "--seed", "1")
    assert code == 0 and f"wrote {out}" in stdout
    pol = load_policy(out)
    assert pol.training["trials_per_iteration"] == 2 and pol.net.seed == 1
    assert pol.training["train_seeds"] == list(range(1100, 1112))
