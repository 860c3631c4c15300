"""Firmware images of 3 and 6 chambers (the host port under ASan + UBSan): INFO sized by
its dims[0], records, TARE, SET_MUX, SET_SIM_PRESSURE and SET_FAULT of N chambers on the
channel map's mux ports, text lines of N fields, PREDICT's batch bound for N, and
malformed input (4-chamber payloads among it) answered without a hang."""

from __future__ import annotations

import os
import re
import struct
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from smartcup import protocol_spec as spec
from smartcup import sensors as sens
from smartcup.fixedpoint.testing import random_model
from smartcup.hil import protocol as proto
from smartcup.hil.hostport import HostFirmware, build_host
from smartcup.hil.launchers import model_header_dir
from smartcup.model.modelfile import save_model

ATM = 10132500

#: chamber count -> the channel map of the test image (mux port of chamber 1..N): 3
#: chambers on a PCA9546A out of order, 6 on a PCA9548A with chamber 1 on port 7
CUPS = {3: (2, 0, 1), 6: (7, 0, 1, 2, 3, 4)}


def n_chamber_header(d: Path, n: int, channel_map: tuple[int, ...]) -> Path:
    """A model header directory for an n-chamber image: the format-2 header of a random
    n-chamber model whose channel map is ``channel_map``."""
    model = random_model(40 + n, chambers=n, channel_map=channel_map)
    d.mkdir(parents=True, exist_ok=True)
    path = d / "model.json"
    save_model(model, path)
    hdr = model_header_dir(path)
    assert hdr is not None
    return hdr


@pytest.fixture(scope="module", params=sorted(CUPS))
def fw(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
       ) -> Iterator[tuple[int, HostFirmware]]:
    n = int(request.param)
    hdr = n_chamber_header(tmp_path_factory.mktemp(f"hdr{n}"), n, CUPS[n])
    exe = build_host(sanitize=True, model_header_dir=hdr)
    with HostFirmware("pty", exe=exe) as f:
        yield n, f
        assert not f.sanitizer_report(), f.sanitizer_report()


@pytest.fixture()
def dev(fw: tuple[int, HostFirmware]) -> Iterator[tuple[int, proto.Device]]:
    n, f = fw
    d = proto.Device(f.url, timeout=1.0)
    d.sync()
    d.clear_faults()
    d.set_sim_pressure([ATM] * n)
    yield n, d
    if not d.closed:
        d.write_raw(b"i")
        d.close()


def _wait_tared(d: proto.Device) -> proto.Info:
    end = time.monotonic() + 3.0
    while not (info := d.info()).tared and time.monotonic() < end:
        time.sleep(0.01)
    return info


def test_info_is_sized_by_its_chamber_count(dev: tuple[int, proto.Device]) -> None:
    n, d = dev
    raw = d.request(proto.CMD_INFO)
    assert len(raw) == spec.info_len(n) == 128 + 5 * n
    assert raw[35] == n  # dims[0] at its fixed offset
    info = _wait_tared(d)
    assert info.n_chambers == n and info.dims[0] == n
    assert info.mux_port == CUPS[n]
    assert info.mux_ports == (8 if n > 4 or max(CUPS[n]) > 3 else 4)
    # the automatic tare of n chambers at one atmosphere
    assert info.tare_cpa == (sens.sensor_roundtrip_cpa(ATM),) * n and info.auto_tared


def test_records_carry_each_chamber_on_its_mux_port(dev: tuple[int, proto.Device]) -> None:
    n, d = dev
    p = [ATM - 1000 * (i + 1) for i in range(n)]
    d.set_sim_pressure(p)
    d.sample()  # a cycle may have started before the new pressures
    raw = d.request(proto.CMD_SAMPLE, timeout=2.0)
    assert len(raw) == spec.record_len(n) == 16 + 9 * n
    s = proto.Sample.parse(raw)
    assert s.n_chambers == n and s.all_valid and s.valid == (1 << n) - 1
    assert s.p_cpa == tuple(sens.sensor_roundtrip_cpa(v) for v in p)
    assert s.raw_status == (0x40,) * n
    tare = d.tare(values=[ATM] * n)
    assert tare == (ATM,) * n
    d.sample()
    s = d.sample()
    assert s.gauge_cpa == tuple(sens.sensor_roundtrip_cpa(v) - ATM for v in p)
    # the stream's records are the same layout
    d.stream_start()
    rec = d.read_stream(timeout=2.0)
    assert d.stream_stop() >= 1
    assert rec is not None and rec.n_chambers == n and rec.all_valid


def test_set_mux_moves_the_chambers(dev: tuple[int, proto.Device]) -> None:
    n, d = dev
    assert d.set_mux() == (d.info().mux_ports, CUPS[n])
    p = [ATM - 1000 * (i + 1) for i in range(n)]
    d.set_sim_pressure(p)
    new = tuple(reversed(range(n)))
    # the firmware reads the new ports; the chips stay where the cup put them: chamber
    # i now reads the chip on port new[i], if there is one
    assert d.set_mux(8, new) == (8, new)
    d.sample()
    s = d.sample()
    for i, port in enumerate(new):
        if port in CUPS[n]:
            assert s.chamber_valid(i)
            assert s.p_cpa[i] == sens.sensor_roundtrip_cpa(p[CUPS[n].index(port)])
        else:
            assert not s.chamber_valid(i) and s.p_cpa[i] == 0
    for bad in ([4] + [0] * n, [8, *new[:-1]], [8] * (n + 1)):  # port out of range, N - 1, dup
        with pytest.raises(proto.DeviceError):
            d.request(proto.CMD_SET_MUX, bytes(bad))
    assert d.set_mux(8 if n > 4 or max(CUPS[n]) > 3 else 4, CUPS[n])[1] == CUPS[n]


def test_faults_of_n_chambers_and_the_mux(dev: tuple[int, proto.Device]) -> None:
    n, d = dev
    last = n - 1
    d.set_fault(last, "nack")
    d.sample()
    s = d.sample()
    assert s.valid == (1 << n) - 1 - (1 << last) and s.status & sens.ST_SENSOR_NACK
    # chambers 1..4 have their own status bit, the others only their valid bit
    assert s.status & sens.ST_CH_INVALID_MASK == ((1 << last) if last < 4 else 0)
    d.clear_faults()
    d.set_fault(spec.fault_target_mux(n), "nack")
    d.sample()
    s = d.sample()
    assert s.valid == 0 and s.status & sens.ST_MUX_NACK
    d.clear_faults()
    with pytest.raises(proto.DeviceError) as e:
        d.set_fault(n + 1, "nack")
    assert e.value.code == proto.ERR_BAD_VALUE
    d.sample()
    assert d.sample().all_valid


def test_text_lines_have_n_fields(fw: tuple[int, HostFirmware],
                                  dev: tuple[int, proto.Device]) -> None:
    n, d = dev
    d.write_raw(bytes([proto.TEXT_STATUS]))
    end = time.monotonic() + 2.0
    status: list[str] = []
    while time.monotonic() < end and not any(ln.startswith("# line") for ln in status):
        if (ln := d.read_text_line(timeout=0.2)) is not None:
            status.append(ln)
    assert any(ln.startswith(f"# sensors {n}, target ") for ln in status)
    chambers = [ln for ln in status if ln.startswith("# chamber ")]
    assert [int(ln.split()[2]) for ln in chambers] == list(range(1, n + 1))
    assert [int(re.search(r"mux port (\d+)", ln).group(1)) for ln in chambers] == list(CUPS[n])
    assert all(ln.endswith("): ok, read errors 0") or "read errors" in ln for ln in chambers)
    fields = " ".join(f"p{i}" for i in range(1, n + 1))
    assert any(f"line: {fields} [Pa]; extended: {fields} [Pa] eq1" in ln for ln in status)
    for extended, count in ((False, n), (True, n + 5)):
        d.start_text_stream(extended=extended)
        got = []
        while len(got) < 5:
            ln = d.read_text_line(timeout=2.0)
            assert ln is not None, "text stream stalled"
            if not ln.startswith("#"):
                got.append(ln.split(" "))
        d.write_raw(bytes([proto.TEXT_IDLE]))
        assert all(len(f) == count for f in got[1:])
        assert all(float(v) > 0 for f in got[1:] for v in f[:n])
        time.sleep(0.05)
        d.pump(0.05)
        d.text_lines.clear()


def test_predict_batch_bound_is_that_of_n(dev: tuple[int, proto.Device]) -> None:
    n, d = dev
    k = spec.predict_max(n)
    assert k == (spec.MAX_PAYLOAD - 1) // (4 * n)
    vec = spec.predict_vector_struct(n)
    g = [[-1000 * (i + 1) - j for i in range(n)] for j in range(k)]
    p = d.request(proto.CMD_PREDICT, bytes([k]) + b"".join(vec.pack(*r) for r in g))
    assert len(p) == 1 + 4 * k and p[0] == k
    with pytest.raises(proto.DeviceError) as e:  # a count above the bound is refused
        d.request(proto.CMD_PREDICT, bytes([k + 1]) + vec.pack(*g[0]) * k)
    assert e.value.code == proto.ERR_BAD_VALUE
    assert d.predict(g[:3]) == [spec.PREDICT_RESULT_STRUCT.unpack_from(p, 1 + 4 * j)
                                for j in range(3)]
    # TRACE takes one gauge vector of N values; its last value is the MLP's angle
    info = d.info()
    tr = d.trace(g[0])
    assert info.trace_supported and len(tr) == info.trace_len
    assert tr[-1] == d.predict([g[0]])[0][1]


def test_malformed_input_never_hangs(dev: tuple[int, proto.Device]) -> None:
    """4-chamber payloads on an n-chamber image, short and long ones, and random bytes:
    every frame is answered (BAD_LENGTH where the length is wrong), and the device still
    answers PING and SAMPLE afterwards."""
    n, d = dev
    four = spec.TARE_VALUES_STRUCT.pack(*([ATM] * 4))
    for cmd, payload in [(proto.CMD_TARE, four),
                         (proto.CMD_SET_SIM_PRESSURE, spec.SET_SIM_PRESSURE_STRUCT.pack(
                             *([ATM] * 4))),
                         (proto.CMD_SET_MUX, bytes([4, 0, 1, 2, 3])),
                         (proto.CMD_TRACE, spec.TRACE_REQUEST_STRUCT.pack(0, 0, 0, 0, 0)),
                         (proto.CMD_PREDICT, bytes([1]) + four),
                         (proto.CMD_TARE, b"\x00" * (4 * n + 1)),
                         (proto.CMD_SET_SIM_PRESSURE, b"\x00" * (4 * n - 1))]:
        with pytest.raises(proto.DeviceError) as e:
            d.request(cmd, payload)
        assert e.value.code == proto.ERR_BAD_LENGTH, (cmd, len(payload))
    rng = __import__("random").Random(n)
    d.write_raw(bytes(rng.randrange(256) for _ in range(4000)) + b"\x00" * 8)
    d.sync()
    assert d.ping(b"n-chamber") == b"n-chamber"
    assert d.sample().n_chambers == n


@pytest.mark.skipif(os.environ.get("SMARTCUP_SKIP_EMULATORS") == "1",
                    reason="emulators disabled")
@pytest.mark.parametrize("board", ["emu-arm", "emu-avr"])
def test_emulated_boards_boot_a_6_chamber_image(board: str, tmp_path: Path) -> None:
    """One 6-chamber image per emulated board: INFO of 6 chambers on the map's ports,
    and a SAMPLE of 6 pressures from the chips sized to the image."""
    from smartcup.hil import launchers

    hdr = n_chamber_header(tmp_path / "hdr", 6, CUPS[6])
    with launchers.launch(board, model_header_dir=hdr) as eb:
        d = proto.Device(eb.url, timeout=2.0, retries=3)
        try:
            d.sync()
            info = d.info()
            assert info.n_chambers == 6 and info.mux_port == CUPS[6] and info.mux_ports == 8
            p = [ATM - 2000 * i for i in range(6)]
            d.set_sim_pressure(p)
            d.sample()
            s = d.sample()
            assert s.all_valid and s.p_cpa == tuple(sens.sensor_roundtrip_cpa(v) for v in p)
            if board == "emu-avr":
                _uno_fits(eb.image)
                _uno_battery(d)
        finally:
            d.close()


def _uno_fits(elf: Path) -> None:
    """The 6-chamber Uno image fits: flash below the 32 KiB minus the boot loader's
    0.5 KiB, static RAM leaving at least 512 B of the 2 KiB for the stack (avr-size)."""
    import subprocess

    out = subprocess.run(["avr-size", "-A", str(elf)], capture_output=True, text=True,
                         check=True).stdout
    sec = {p[0]: int(p[1]) for p in (ln.split() for ln in out.splitlines())
           if len(p) >= 2 and p[1].isdigit()}
    assert sec[".text"] + sec[".data"] <= 32 * 1024 - 512
    assert sec[".data"] + sec[".bss"] + sec.get(".noinit", 0) <= 2048 - 512


def _uno_battery(d: proto.Device) -> None:
    """The 6-chamber Uno through its deepest paths (a full PREDICT batch, the self-test,
    the '?' report, the extended text line, an averaging TARE, SET_MUX): at least 256 B
    of its stack never used afterwards (stack painting, INFO stack_unused)."""
    k = spec.predict_max(6)
    assert len(d.predict([[-1000 * i - j for i in range(6)] for j in range(k)])) == k
    assert d.selftest().ok
    assert len(d.tare(n=4)) == 6
    assert d.set_mux()[1] == CUPS[6]
    d.write_raw(bytes([proto.TEXT_STATUS]))
    d.start_text_stream(extended=True)
    lines: list[str] = []
    end = time.monotonic() + 10.0
    while time.monotonic() < end and len([ln for ln in lines if not ln.startswith("#")]) < 3:
        if (ln := d.read_text_line(timeout=1.0)) is not None:
            lines.append(ln)
    d.write_raw(bytes([proto.TEXT_IDLE]))
    assert any(ln.startswith("# sensors 6, target ") for ln in lines)
    assert [len(ln.split(" ")) for ln in lines if not ln.startswith("#")][-1] == 6 + 5
    time.sleep(0.2)
    d.pump(0.2)
    unused = d.info().stack_unused
    assert unused is not None and unused >= 256, f"{unused} B of the Uno's stack never used"


@pytest.mark.parametrize("n", [3, 6])
def test_record_rows_and_stream_lines_of_n_chambers(n: int) -> None:
    """`record`'s columns p1_pa..pN_pa / tare1_pa..tareN_pa, with p_i - p_atm exactly the
    device's gauge; the stream's line parser and CSV header for N fields."""
    from types import SimpleNamespace

    from smartcup.commands.record import _row, header
    from smartcup.hil.streaming import StreamRow, parse_text_line

    cols = header(n).split(",")
    assert cols[:n] == [f"p{i}_pa" for i in range(1, n + 1)]
    assert cols[n:n + 6] == ["p_atm_pa", "phi_deg", "delta_mm", "pose_id", "cup_id", "cycle"]
    assert cols[n + 6:] == [f"tare{i}_pa" for i in range(1, n + 1)]
    tare = [10132500 + 7 * i for i in range(n)]
    g = [-150001 * (i + 1) + 3 * i for i in range(n)]
    s = SimpleNamespace(p_cpa=[t + x for t, x in zip(tare, g, strict=True)], gauge_cpa=g,
                        cycle=9)
    cells = _row(s, 30.0, 10.5, 2, 1).split(",")
    assert len(cells) == len(cols)
    p_atm = (200 * sum(tare) + n) // (2 * n)  # 0.0001 Pa, the mean rounded half up
    assert round(float(cells[n]) * 10000) == p_atm
    for i in range(n):  # exact: every value is an integer number of 0.0001 Pa
        assert round(float(cells[i]) * 10000) - p_atm == 100 * g[i]
        assert cells[n + 6 + i] == f"{tare[i] / 100:.2f}"
    assert cells[n + 1:n + 6] == ["30", "10.5", "2", "1", "9"]
    # the stream: the lab line has N fields, the extended line N + 5
    lab = " ".join(f"{101325 - i}.5" for i in range(n))
    row = parse_text_line(lab, 0.0, n)
    assert row is not None and row.p_pa == tuple(101325 - i + 0.5 for i in range(n))
    ext = parse_text_line(lab + " 12.34 nan 0800 contact 1", 0.0, n)
    assert ext is not None and (ext.eq1_deg, ext.status, ext.state, ext.mlp_ooe) == (
        12.34, 0x0800, "contact", 1)
    assert StreamRow.csv_header(n).split(",")[1:n + 1] == [f"p{i}_pa" for i in range(n)]
    assert StreamRow.csv_header(4) == StreamRow.CSV_HEADER


def test_stream_and_record_commands_on_an_n_chamber_board(
        fw: tuple[int, HostFirmware], run_cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """`smartcup stream` writes N pressures per row, with and without the simulated sweep
    of an N-chamber cup; `record` writes p1_pa..pN_pa and N tares of such a cup."""
    n, f = fw
    for extra in (["--no-sweep"], []):
        out = tmp_path / "s.csv"
        code, _, err = run_cli("stream", "--port", f.url, "--duration", "0.5", *extra,
                               "--quiet", "--csv", out)
        assert code == 0, err
        lines = out.read_text().splitlines()
        assert lines[0].split(",")[1:n + 2] == [f"p{i}_pa" for i in range(n)] + ["eq1_deg"]
        assert len(lines) > 2 and all(len(ln.split(",")) == n + 9 for ln in lines[1:])
    rec = tmp_path / "r.csv"
    code, _, err = run_cli("record", "--port", f.url, "--out", rec, "--yaw", "0", "--offset",
                           "10", "--samples-per-pose", "2")
    assert code == 0, err
    head, *rows = rec.read_text().splitlines()
    cols = head.split(",")
    assert cols[:n + 1] == [f"p{i}_pa" for i in range(1, n + 1)] + ["p_atm_pa"]
    assert cols[-n:] == [f"tare{i}_pa" for i in range(1, n + 1)]
    assert len(rows) == 2 and all(len(r.split(",")) == len(cols) for r in rows)


@pytest.mark.parametrize("n", [3, 4, 6, 8])
def test_host_parses_info_and_records_of_any_count(n: int) -> None:
    """INFO is sized by dims[0] at its fixed offset, a record by its length; a reply whose
    length fits no chamber count (or not its dims[0]) is a ProtocolError, one line."""
    f = {x.name: x for x in spec.info_fields(n)}
    raw = bytearray(spec.info_len(n))
    raw[f["dims"].offset] = n
    for i in range(n):
        raw[f["mux_port"].offset + i] = n - 1 - i
        struct.pack_into("<i", raw, f["tare_cpa"].offset + 4 * i, 1000 + i)
    struct.pack_into("<I", raw, f["missed_deadlines"].offset, 77)
    info = proto.Info.parse(bytes(raw))
    assert info.n_chambers == n and info.mux_port == tuple(range(n - 1, -1, -1))
    assert info.tare_cpa == tuple(1000 + i for i in range(n)) and info.missed_deadlines == 77
    for bad in (bytes(raw[:-1]), bytes(raw) + b"\0"):
        with pytest.raises(proto.ProtocolError, match="INFO reply"):
            proto.Info.parse(bad)
    raw[f["dims"].offset] = 2
    with pytest.raises(proto.ProtocolError, match="INFO reply"):
        proto.Info.parse(bytes(raw))
    vals = [7, 9, *range(1, n + 1), *range(-1, -n - 1, -1), *([0x40] * n), (1 << n) - 1, 2,
            0x8000, 100, 35999]
    rec = proto.Sample.parse(spec.record_struct(n).pack(*vals))
    assert rec.n_chambers == n and rec.all_valid and rec.gauge_cpa[-1] == -n
    assert (rec.status, rec.mlp, rec.state) == (0x8000, 35999, 2)
    for length in (spec.record_len(n) - 1, spec.record_len(n) + 1, spec.record_len(8) + 9):
        with pytest.raises(proto.ProtocolError, match="sample record"):
            proto.Sample.parse(bytes(length))


@pytest.mark.parametrize("fw", [n for n in sorted(CUPS) if n >= 6], indirect=True)
def test_chambers_5_and_6_failing_show_in_valid_only(dev: tuple[int, proto.Device]) -> None:
    """The status word (u16) has every bit assigned, so chambers 5..8 have no CHk_INVALID
    bit: a 6-chamber image whose chambers 5 and 6 fail reports them by their clear bits
    of `valid`, 0 pressures, the reason bits, `nan` in the text line and the `?` lines."""
    n, d = dev
    d.set_fault(4, "nack")
    d.set_fault(5, "integrity")
    d.sample()
    s = d.sample()
    assert s.valid == 0b001111
    assert s.status & sens.ST_CH_INVALID_MASK == 0  # chambers 1..4 all valid
    assert s.status & 0x07F0 == sens.ST_SENSOR_NACK | sens.ST_INTEGRITY
    assert s.status & sens.ST_NO_ANGLE and s.state == 0  # UNKNOWN
    assert s.p_cpa[4:] == (0, 0) and s.gauge_cpa[4:] == (0, 0)
    assert s.raw_status[4:] == (0xFF, 0x44)  # chamber 5 unread, chamber 6's status byte
    assert all(p == sens.sensor_roundtrip_cpa(ATM) for p in s.p_cpa[:4])
    d.start_text_stream(extended=True)
    line = None
    end = time.monotonic() + 2.0
    while line is None and time.monotonic() < end:
        ln = d.read_text_line(timeout=0.5)
        if ln is not None and not ln.startswith("#"):
            line = ln.split(" ")
    d.write_raw(bytes([proto.TEXT_IDLE]))
    assert line is not None and len(line) == n + 5
    assert line[4:6] == ["nan", "nan"] and all(v != "nan" for v in line[:4])
    assert int(line[n + 2], 16) == s.status and line[n + 3] == "unknown"
    time.sleep(0.05)
    d.pump(0.05)
    d.text_lines.clear()
    d.write_raw(bytes([proto.TEXT_STATUS]))
    status: list[str] = []
    end = time.monotonic() + 2.0
    while time.monotonic() < end and not any(ln.startswith("# line") for ln in status):
        if (ln := d.read_text_line(timeout=0.2)) is not None:
            status.append(ln)
    chambers = {int(ln.split()[2]): ln for ln in status if ln.startswith("# chamber ")}
    assert "): NOT RESPONDING, read errors " in chambers[5]  # NACKed: absent from the scan
    assert "): ok, read errors " in chambers[6] and not chambers[6].endswith(" errors 0")
    # (chambers 1..4 answer; their error counts hold the module's earlier faults)
    assert all("): ok, read errors " in chambers[i] for i in range(1, 5))
    d.clear_faults()
    d.sample()
    assert d.sample().all_valid
