"""The predictor registry: what it lists, that its implementations agree bit for bit, and
that every command selecting from it refuses an unknown name with one error line."""

from __future__ import annotations

import numpy as np
import pytest

from smartcup.errors import SmartcupError
from smartcup.fixedpoint.testing import random_gauge_pa, random_model
from smartcup.predictors import (
    PREDICTORS,
    OpenOptions,
    Predictor,
    get,
    names,
    register,
)


def test_registry_lists_the_predictors():
    assert names() == ["float", "onnx", "int", "c", "device", "xtensa-gcc", "xtensa-llvm"]
    assert names("float") == ["float", "onnx"]
    assert names("integer") == ["int", "c", "device", "xtensa-gcc", "xtensa-llvm"]
    assert names("integer", aliases=True) == ["int", "c", "host", "device", "xtensa-gcc",
                                              "xtensa-llvm"]
    assert get("host") is PREDICTORS["c"]  # one engine, two names
    assert [p.name for p in PREDICTORS.values() if p.device] == ["device"]
    assert PREDICTORS["device"].verify_vectors == 20_000
    assert PREDICTORS["c"].verify_vectors == 1_000_000
    assert PREDICTORS["xtensa-gcc"].verify_vectors == PREDICTORS["xtensa-llvm"].verify_vectors \
        == 100_000
    assert all(p.description for p in PREDICTORS.values())


def test_registry_refuses_duplicate_and_unknown_names():
    with pytest.raises(ValueError, match="already registered"):
        register(Predictor("host", "x", "integer", lambda m, o: None))  # type: ignore
    with pytest.raises(SmartcupError, match=r"unknown engine 'nope' \(known: float, onnx, "
                                            r"int, c, host, device, xtensa-gcc, xtensa-llvm\)"):
        get("nope")
    with pytest.raises(SmartcupError, match="'onnx' is a float predictor"):
        get("onnx", kind="integer")


def test_sessions_agree_and_name_what_they_were_opened_as():
    model = random_model(7)
    rng = np.random.default_rng(3)
    g_pa = np.round(random_gauge_pa(3000, rng), 2)
    g = np.rint(g_pa * 100).astype(np.int64)
    db = rng.integers(0, 3000, len(g))
    with get("int").open(model) as a, get("c").open(model, OpenOptions(), "host") as b:
        assert (a.name, b.name, b.kind) == ("int", "host", "integer")
        assert a.model_hash() == b.model_hash()
        ra = a.predict_cpa(g, db, flags=True)
        rb = b.predict_cpa(g, db, flags=True)
        for f in ("eq1_cdeg", "mlp_cdeg", "out_of_envelope"):
            assert np.array_equal(getattr(ra, f), getattr(rb, f)), f
        assert np.array_equal(a.trace(g[:50]), b.trace(g[:50]))
        ta, tb = a.predict_cpa(g[:50], 0, trace=True), b.predict_cpa(g[:50], 0, trace=True)
        assert np.array_equal(ta.trace, tb.trace)
        # Pa in: rint(100 Pa) cPa, degrees = centidegrees / 100, NaN for 65535
        pa = a.predict(g_pa, 12.5)
        ref = a.predict_cpa(g, 1250, flags=True)
        assert np.array_equal(pa.eq1_cdeg, ref.eq1_cdeg)
        assert np.array_equal(pa.mlp_cdeg, ref.mlp_cdeg)
        nd = ref.eq1_cdeg == 0xFFFF
        assert nd.any() and np.isnan(pa.eq1_deg[nd]).all()
        assert np.array_equal(pa.eq1_deg[~nd], ref.eq1_cdeg[~nd] / 100.0)
        only = a.predict_cpa(g, 0, outputs=("eq1",))
        assert only.mlp_cdeg is None and only.eq1_cdeg is not None
    with get("float").open(model) as f, get("onnx").open(model) as o:
        assert f.kind == o.kind == "float"
        x, y = f.predict(g_pa, 10.0), o.predict(g_pa, 10.0)
        assert np.array_equal(x.eq1_deg, y.eq1_deg, equal_nan=True)  # both numpy eq. 1
        # float32 onnxruntime vs float64 numpy: 1e-3 deg is > 100x their measured gap
        d = (x.mlp_deg - y.mlp_deg + 180.0) % 360.0 - 180.0
        assert np.abs(d).max() < 1e-3
        assert x.eq1_cdeg is None and x.out_of_envelope is None


def test_int_session_runs_eq1_for_a_head_without_an_integer_mlp():
    with get("int").open(random_model(1, head="sigmoid360")) as s:
        out = s.predict(-np.array([[0.0, 0, 0, 100.0]]), 0.0, ("eq1",))
        assert out.eq1_cdeg.tolist() == [4500]  # 100 Pa of vacuum in chamber 4: 45 deg
        with pytest.raises(SmartcupError, match="sigmoid360' has no integer path"):
            s.predict(-np.array([[0.0, 0, 0, 100.0]]), 0.0, ("mlp",))


def test_commands_select_from_the_registry():
    from smartcup.model.evaluation import METHODS as EVAL
    from smartcup.search.methods import METHODS as SEARCH

    assert [(m.name, m.predictor, m.output) for m in EVAL.values()] == [
        ("model_based", "float", "eq1"), ("mlp", "float", "mlp"),
        ("model_based_int", "int", "eq1"), ("mlp_int", "int", "mlp")]
    assert SEARCH == {"eq1": ("float", "eq1"), "mlp": ("float", "mlp"),
                      "eq1_int": ("int", "eq1"), "mlp_int": ("int", "mlp"),
                      "device": ("device", "mlp"), "device_eq1": ("device", "eq1"),
                      "device_policy": ("device", "policy"),
                      "lab": ("lab", "eq1"), "policy": ("policy", "mlp"),
                      "policy_int": ("policy_int", "mlp")}
    # every search method but the lab's rule and the search policy (no predictor: their
    # own direction rule) is a registered predictor's output
    from smartcup.predictors import names

    assert {p for p, _ in SEARCH.values()} - {"lab", "policy", "policy_int"} <= set(names())


def _one_error_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("smartcup: error: "), err
    assert "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize(("args", "message"), [
    (("predict", "--engine", "nope"), "invalid choice: 'nope'"),
    (("evaluate", "--methods", "nope"), "unknown method nope"),
    (("verify", "--engine", "nope"), "unknown engine 'nope'"),
    (("verify", "--engine", "float"), "'float' is a float predictor"),
    (("verify", "--engine", "c", "--port", "socket://127.0.0.1:9"), "not c"),
    (("search", "--method", "nope"), "unknown method 'nope'"),
])
def test_every_command_refuses_an_unknown_name_in_one_line(args, message, capsys,
                                                           small_sweep_csv):
    from smartcup.cli import main

    full = [*args, "--data", str(small_sweep_csv)] if args[0] in ("predict", "evaluate") \
        else list(args)
    try:
        code = main(full)
    except SystemExit as exc:  # argparse's choices: the CLI's one-line usage error
        code = int(exc.code or 0)
    assert code == 2
    assert message in _one_error_line(capsys.readouterr().err)


def test_predict_refuses_device_options_for_a_host_engine(capsys, small_sweep_csv):
    from smartcup.cli import main

    assert main(["predict", "--data", str(small_sweep_csv), "--engine", "int", "--port",
                 "socket://127.0.0.1:9"]) == 2
    assert "engine int is not one" in _one_error_line(capsys.readouterr().err)
    assert main(["predict", "--data", str(small_sweep_csv), "--engine", "device"]) == 2
    assert "needs --port URL or --board NAME" in _one_error_line(capsys.readouterr().err)
