"""The one PREDICT path (smartcup.hil.protocol.PredictPipe) against an in-process device
that answers with the Python integer reference and loses chosen frames: every vector
gets the reference's angles under its own dead-band, whichever request or reply is lost
and wherever in the window, including a lost SET_DEADBAND whose later neighbours the
device already applied."""

from __future__ import annotations

import numpy as np
import pytest

from smartcup import protocol_spec as ps
from smartcup.fixedpoint import reference as ref
from smartcup.hil import protocol as pr
from smartcup.predictors import IntSession


class LossyDevice:
    """A serial-like object (read / write / in_waiting / timeout) that is a device: PING,
    SET_DEADBAND and PREDICT, answered in request order. Request frames are numbered from
    1; those in ``drop_request`` are never seen, those in ``drop_reply`` are executed but
    their reply is lost. ``error_on`` frames get an ERROR BAD_VALUE reply."""

    name = "lossy"

    def __init__(self, im, drop_request=(), drop_reply=(), error_on=()) -> None:
        self.im = im
        self.timeout: float | None = 0.0
        self.split = pr.StreamSplitter()
        self.out = bytearray()
        self.n = 0
        self.deadband = ps.DEADBAND_DEFAULT_CPA
        self.drop_request, self.drop_reply = set(drop_request), set(drop_reply)
        self.error_on = set(error_on)
        self.cmds: list[int] = []  # every request frame seen, in order

    def reply(self, fr: pr.Frame) -> bytes:
        if fr.cmd == ps.CMD_PING:
            return pr.encode_frame(fr.cmd | ps.REPLY_FLAG, fr.seq, fr.payload)
        if fr.cmd == ps.CMD_SET_DEADBAND:
            (self.deadband,) = ps.SET_DEADBAND_STRUCT.unpack(fr.payload)
            return pr.encode_frame(fr.cmd | ps.REPLY_FLAG, fr.seq, fr.payload)
        assert fr.cmd == ps.CMD_PREDICT
        n = fr.payload[0]
        g = np.frombuffer(fr.payload, dtype="<i4", offset=1).reshape(n, 4).astype(np.int64)
        eq1 = ref.eq1_predict(g, self.deadband)
        mlp = ref.mlp_predict(self.im, g)
        out = bytes([n]) + b"".join(ps.PREDICT_RESULT_STRUCT.pack(int(a), int(b))
                                    for a, b in zip(eq1, mlp, strict=True))
        return pr.encode_frame(fr.cmd | ps.REPLY_FLAG, fr.seq, out)

    def write(self, data: bytes) -> int:
        for it in self.split.feed(data):
            if not isinstance(it, pr.Frame):
                continue
            self.n += 1
            if self.n in self.drop_request:
                continue
            self.cmds.append(it.cmd)
            if self.n in self.error_on:
                self.out += pr.encode_frame(ps.CMD_ERROR, it.seq,
                                            bytes([ps.ERR_BAD_VALUE, it.cmd]))
                continue
            r = self.reply(it)
            if self.n not in self.drop_reply:
                self.out += r
        return len(data)

    @property
    def in_waiting(self) -> int:
        return len(self.out)

    def read(self, size: int = 1) -> bytes:
        data = bytes(self.out[:size])
        del self.out[:size]
        return data

    def close(self) -> None:
        pass


@pytest.fixture(scope="module")
def im():
    from smartcup.fixedpoint.quantize import quantize
    from smartcup.model.modelfile import load_model
    from smartcup.paths import default_model_path

    return quantize(load_model(default_model_path()))


def vectors(n: int = 300, seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    g = rng.integers(-400_000, 400_000, size=(n, 4))
    db = rng.choice([0, 1000, 25_000, 90_000], size=n)  # 4 dead-band groups
    return g, db


def expected(im, g: np.ndarray, db: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r = IntSession.of_int_model(im).predict_cpa(g, db.astype(np.uint32))
    return r.cdeg("eq1"), r.cdeg("mlp")


def run(im, window: int, **loss) -> tuple[LossyDevice, pr.PredictPipe, tuple]:
    fake = LossyDevice(im, **loss)
    dev = pr.Device(fake, timeout=0.3, retries=2)
    pipe = pr.PredictPipe(dev, window, timeout=0.3)
    g, db = vectors()
    eq1, mlp, left = pipe.run(g, db, ps.DEADBAND_DEFAULT_CPA)
    return fake, pipe, (g, db, eq1, mlp, left)


def test_without_loss_every_vector_is_the_reference_and_frames_are_counted(im) -> None:
    fake, pipe, (g, db, eq1, mlp, left) = run(im, window=8)
    want = expected(im, g, db)
    assert np.array_equal(eq1, want[0]) and np.array_equal(mlp, want[1])
    # sorted, the groups are 0, 1000, 25000, 90000: each needs its SET_DEADBAND, even
    # 1000 (the device's own), since 0 comes first
    n_groups = len(np.unique(db))
    sizes = [int((db == v).sum()) for v in np.unique(db)]
    want_predict = sum(-(-s // ps.PREDICT_MAX) for s in sizes)
    assert pipe.predict_frames == want_predict
    assert pipe.frames == want_predict + n_groups  # 0 differs from the default 1000 too
    assert pipe.recoveries == 0 and fake.deadband == left == 90_000
    assert fake.cmds.count(ps.CMD_SET_DEADBAND) == n_groups


@pytest.mark.parametrize("loss", [
    {"drop_request": {3}},  # a PREDICT lost on its way, later ones answered
    {"drop_reply": {5, 6}},  # two replies lost in a row
    {"drop_request": {1}},  # the first SET_DEADBAND lost: the window ran under 1000 cPa
    {"drop_reply": {9}},  # a SET_DEADBAND's reply lost (applied)
    {"drop_request": {12}, "drop_reply": {13, 14}},  # a loss during a recovery
])
@pytest.mark.parametrize("window", [1, 4, 48])
def test_lost_frames_are_recovered_with_the_right_dead_band(im, loss, window) -> None:
    fake, pipe, (g, db, eq1, mlp, left) = run(im, window=window, **loss)
    want = expected(im, g, db)
    assert np.array_equal(eq1, want[0]), int((eq1 != want[0]).sum())
    assert np.array_equal(mlp, want[1])
    assert pipe.recoveries >= 1
    assert fake.deadband == left  # what the pipe says is in force is what the device has


def test_the_last_frame_lost_is_recovered_after_the_timeout(im) -> None:
    n_frames = run(im, window=8)[1].frames
    _fake, pipe, (g, db, eq1, mlp, _left) = run(im, window=8, drop_reply={n_frames})
    want = expected(im, g, db)
    assert np.array_equal(eq1, want[0]) and np.array_equal(mlp, want[1])
    assert pipe.recoveries == 1


def test_device_predict_recovers_under_the_devices_dead_band(im) -> None:
    fake = LossyDevice(im, drop_request={2}, drop_reply={4})
    dev = pr.Device(fake, timeout=0.3, window=4)
    g, _db = vectors(100)
    got = np.array(dev.predict(g.tolist()))
    want = expected(im, g, np.full(len(g), ps.DEADBAND_DEFAULT_CPA))
    assert np.array_equal(got[:, 0], want[0]) and np.array_equal(got[:, 1], want[1])
    assert ps.CMD_SET_DEADBAND not in fake.cmds


def test_an_error_reply_is_a_one_line_device_error(im) -> None:
    fake = LossyDevice(im, error_on={2})
    pipe = pr.PredictPipe(pr.Device(fake, timeout=0.3), window=4, timeout=0.3)
    g, db = vectors(60)
    with pytest.raises(pr.DeviceError, match="BAD_VALUE") as exc:
        pipe.run(g, db, ps.DEADBAND_DEFAULT_CPA)
    assert "\n" not in str(exc.value)


def test_a_device_that_never_answers_is_a_timeout_error(im) -> None:
    fake = LossyDevice(im, drop_request=set(range(1, 1000)))
    pipe = pr.PredictPipe(pr.Device(fake, timeout=0.05, retries=1), window=4, timeout=0.05)
    g, db = vectors(30)
    with pytest.raises(pr.DeviceTimeoutError, match="no reply"):
        pipe.run(g, db, ps.DEADBAND_DEFAULT_CPA)


def test_vectors_the_frame_cannot_carry_are_refused(im) -> None:
    dev = pr.Device(LossyDevice(im), timeout=0.3)
    with pytest.raises(ValueError, match="int32"):
        dev.predict([(2**31, 0, 0, 0)])
    with pytest.raises(ValueError, match="same number of values"):
        dev.predict([(1, 2, 3, 4), (4, 5, 6), (7, 8, 9, 1)])
    with pytest.raises(ValueError, match="shape"):  # fewer values than any cup's chambers
        dev.predict([(1, 2), (3, 4)])
    assert dev.predict([]) == []
