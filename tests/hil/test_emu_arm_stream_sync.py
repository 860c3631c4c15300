"""emu-arm: ``smartcup stream``'s simulated sweep never pairs one pose's tare with another
pose's pressures (eq. 1 would not show it, it is tare-shift invariant; the MLP does), its
outputs are created with their directories, and ``verify --board --data`` reads .mat logs."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

pytestmark = [pytest.mark.emu, pytest.mark.cross]


@pytest.fixture(scope="module")
def sweep_tares() -> dict[tuple[int, ...], int]:
    """Reported pressure vector (cPa, after the chips' counts round trip) -> the tare of
    its pose, from the simulator with the parameters ``stream`` uses by default."""
    from smartcup.dataset.simulator import SimParams, simulate
    from smartcup.sensors import sensor_roundtrip_cpa

    sim = simulate(SimParams(offsets_mm=[10.0], yaw_step_deg=5.0, samples_per_pose=4), seed=0)
    out: dict[tuple[int, ...], int] = {}
    for p, t in zip(sim.p, sim.p_atm, strict=True):
        key = tuple(sensor_roundtrip_cpa(round(v * 100)) for v in p)
        assert out.setdefault(key, round(t * 100)) == round(t * 100)  # unique per pose
    return out


@pytest.fixture(scope="module")
def int_model():
    from smartcup.commands.verify import load_int_model

    return load_int_model(None)[1]


def check_rows(rows: list[tuple[list[int], int, int]], tares: dict[tuple[int, ...], int],
               im) -> None:
    """Every row (pressures cPa, eq1 cdeg, mlp cdeg) equals the Python integer reference
    of its pressures minus the tare of the pose they belong to."""
    from smartcup.fixedpoint import reference as ref

    assert len(rows) > 100
    g = np.array([[p - tares[tuple(ps)] for p in ps] for ps, _, _ in rows], dtype=np.int64)
    want_mlp = ref.mlp_predict(im, g)
    want_eq1 = ref.eq1_predict(g, 1000)  # the firmware's default dead-band, 10 Pa
    got_mlp = np.array([m for _, _, m in rows])
    got_eq1 = np.array([e for _, e, _ in rows])
    bad = np.flatnonzero((got_mlp != want_mlp) | (got_eq1 != want_eq1))
    assert not len(bad), [(rows[k], int(want_eq1[k]), int(want_mlp[k])) for k in bad[:5]]


def cdeg(text: str) -> int:
    return 0xFFFF if text == "nan" else round(float(text) * 100)


def test_text_stream_rows_match_the_reference_and_outputs_get_directories(
        run_cli, tmp_path, sweep_tares, int_model):
    """The lab's text stream (the default), CSV and plot into missing directories."""
    out = tmp_path / "st" / "s.csv"
    png = tmp_path / "np" / "d" / "x.png"
    code, _, err = run_cli("stream", "--board", "emu-arm", "--csv", out, "--plot", png,
                           "--duration", "2.5", "--quiet")
    assert code == 0, err
    assert png.stat().st_size > 0 and not list(png.parent.glob("*.tmp.png"))
    rows = []
    for r in csv.DictReader(out.open()):
        assert r["status"] in ("0000", "2000"), r  # valid, or inside the eq. 1 dead-band
        ps = [round(float(r[f"p{i}_pa"]) * 100) for i in range(4)]
        rows.append((ps, cdeg(r["eq1_deg"]), cdeg(r["mlp_deg"])))
    # the sweep crosses about 30 poses in 2.5 s on a quiet machine (QEMU's pace sets how
    # many): rows from several poses show that the scene moved under the stream
    assert len({sweep_tares[tuple(ps)] for ps, _, _ in rows}) >= 3
    check_rows(rows, sweep_tares, int_model)
    assert "straddled a pose change" in err  # the dropped rows are counted


def test_binary_stream_rows_match_the_reference(sweep_tares, int_model):
    """The binary stream keeps every record from the barrier cycle on."""
    from smartcup.hil import protocol as pr
    from smartcup.hil.launchers import launch, model_header_dir
    from smartcup.hil.streaming import StreamSession, SweepDriver

    with launch("emu-arm", model_header_dir=model_header_dir(None)) as eb, \
            pr.Device(eb.url, timeout=1.0) as dev:
        sweep = SweepDriver(dev)
        session = StreamSession(dev, binary=True, sweep=sweep)
        with session:
            got = list(session.rows(2.0))
    rows = []
    for r in got:
        assert r.status in (0, 0x2000) and r.cycle is not None
        assert not any(math.isnan(v) for v in r.p_pa)
        rows.append(([round(v * 100) for v in r.p_pa],
                     0xFFFF if math.isnan(r.eq1_deg) else round(r.eq1_deg * 100),
                     round(r.mlp_deg * 100)))
    cycles = [r.cycle for r in got]
    assert cycles == sorted(cycles)
    # only cycles around pose changes are missing (a pose lasts 80 ms, ~13 cycles)
    assert 0 < session.dropped < len(got) / 2
    check_rows(rows, sweep_tares, int_model)


def test_verify_on_the_board_reads_mat_logs(run_cli, lab_mat_log):
    """``verify --board emu-arm --data log.mat`` loads the lab's log as the host engine
    does (it asked the CSV reader and failed)."""
    mat = lab_mat_log
    code, out, err = run_cli("verify", "--board", "emu-arm", "--vectors", "1", "--data", mat,
                             "--sensor-vectors", "0")
    assert code == 0, err
    assert "10 vectors" in out and "mismatches: 0" in out
