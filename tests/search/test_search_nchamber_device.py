"""`search --chambers N` with the firmware in the loop: the device's trials are the integer
reference's step for step, for a 6-chamber cup on emu-arm and a 3-chamber cup on emu-avr
(format-2 images; the model a seeded random one of that chamber count)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from smartcup.fixedpoint.testing import random_model
from smartcup.model.modelfile import save_model


@pytest.mark.emu
@pytest.mark.parametrize(("board", "n"), [("emu-arm", 6), ("emu-avr", 3)])
def test_device_in_the_loop_identical_step_for_step(board: str, n: int, tmp_path: Path,
                                                    run_cli) -> None:
    model = tmp_path / f"cup{n}.json"
    save_model(random_model(70 + n, chambers=n), model)
    out = tmp_path / "search.json"
    code, _, err = run_cli("search", "--chambers", n, "--method", "mlp_int,device,eq1_int,"
                           "device_eq1", "--controller", "plain,trek", "--board", board,
                           "--model", model, "--trials", 3, "--steps", 30, "--seed", 5,
                           "--json", out)
    assert code == 0, err
    doc = json.loads(out.read_text())
    agree = {(a["device"], a["controller"]): a for a in doc["device_agreement"]}
    assert set(agree) == {(d, c) for d in ("device", "device_eq1") for c in ("plain", "trek")}
    for a in agree.values():
        assert a["identical"] == a["trials"] == 3
