"""n-chamber images on the emulated boards: `verify --board` on a 3-chamber emu-arm and a
6-chamber emu-avr image (format-2 headers with a channel map and a body offset) gives 0
mismatches on injected vectors and through the simulated sensor chips."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from smartcup.fixedpoint.testing import random_model
from smartcup.model.modelfile import save_model

#: board -> (chambers, channel map, body offset): 3 chambers out of order on a PCA9546A,
#: 6 on a PCA9548A with chamber 1 on port 7
CASES = {"emu-arm": (3, (2, 0, 1), 200.0), "emu-avr": (6, (7, 0, 1, 2, 3, 4), 12.5)}


@pytest.mark.parametrize("board", sorted(CASES))
def test_verify_n_chamber_image(board: str, tmp_path: Path, run_cli) -> None:
    n, cmap, off = CASES[board]
    model = tmp_path / f"cup{n}.json"
    save_model(random_model(60 + n, chambers=n, channel_map=cmap, body_offset_deg=off), model)
    out = tmp_path / "verify.json"
    code, stdout, err = run_cli("verify", "--model", model, "--board", board, "--vectors",
                                "1500", "--sensor-vectors", "150", "--json", out)
    assert code == 0, err
    doc = json.loads(out.read_text())
    assert doc["mismatches"] == 0
    assert doc["vectors"] == 1500
    assert "mismatches: 0" in stdout
    assert "sensor path" in stdout and "mismatches 0" in stdout.split("sensor path")[1]
