"""A simulated scene for an emulated board: the host drives the emulated pressure chips
while any serial tool talks to the firmware (``smartcup emulate --scene``).

:class:`Scene` gives the cup's absolute chamber pressures (cPa) at time ``t`` since the
scene started, from the project's simulator physics (:mod:`smartcup.dataset.geometry` covered
fractions, :func:`smartcup.dataset.simulator.empirical_vacuum_pa` -- the published law -- and one
drawn cup's chamber gains and wall errors, plus 6 Pa of sensor noise). The cup has the
image's chamber count (``chambers``, 3..8: chambers as equal sectors, the n-chamber
law of :mod:`smartcup.dataset.simulator`). Every scene starts
with ``free_s`` seconds in free air at the chips' boot pressure (101325 Pa in every
chamber), so the firmware's automatic tare sees the atmosphere; then:

* ``free`` -- stays in free air (no direction from either method);
* ``edge:OFFSET_MM:YAW_DEG`` -- the cup at a plate edge, lateral offset and yaw fixed;
* ``sweep`` -- the cup at a plate edge (offset 10 mm, the cup's radius: the edge
  crosses the centre) while the yaw turns slowly (``yaw_rate`` deg/s, 10 by default).

:class:`SceneProxy` sits between the board and the user: it connects to the board's
serial URL itself and serves the user a URL of its own (loopback TCP, or a pty), forwards
bytes both ways unchanged, writes one SET_SIM_PRESSURE frame to the board every
``1 / rate_hz`` s (only between the user's frames, never inside one) and removes the
board's replies to those frames from what the user sees. The injected frames use
sequence number 0, which :class:`smartcup.hil.protocol.Device` never uses, so the proxy's
replies are told from the user's exactly. A user that sets the pressures itself (a
SET_SIM_PRESSURE or SET_FAULT frame from the user, e.g. ``smartcup verify`` through the
proxy) pauses the scene for ``yield_s`` seconds after each such frame.
"""

from __future__ import annotations

import contextlib
import math
import os
import selectors
import socket
import termios
import time
import tty
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from smartcup import protocol_spec as spec
from smartcup.chambers import N_CHAMBERS_PAPER
from smartcup.errors import SmartcupError
from smartcup.hil import protocol as pr
from smartcup.sensors import FULL_SCALE_CPA

#: The emulated chips' pressure at boot (every port), cPa.
BOOT_P_CPA = 10132500
SWEEP_OFFSET_MM = 10.0


@dataclass
class Scene:
    """Where the cup is: ``kind`` free / edge / sweep (see the module docstring)."""

    kind: str = "sweep"
    offset_mm: float = SWEEP_OFFSET_MM
    yaw_deg: float = 0.0
    yaw_rate_deg_s: float = 10.0
    free_s: float = 0.5
    radius_mm: float = 10.0
    noise_pa: float = 6.0
    seed: int = 0
    chambers: int = N_CHAMBERS_PAPER

    def __post_init__(self) -> None:
        from smartcup.dataset.simulator import SimParams, draw_cup

        rng = np.random.default_rng(self.seed)
        self._cup = draw_cup(SimParams(n_chambers=self.chambers), rng)
        self._rng = np.random.default_rng(self.seed + 1)

    @property
    def n_chambers(self) -> int:
        """The chambers of the scene's cup (its pressure vectors' length)."""
        return len(self._cup.gains)

    def pose(self, t: float) -> tuple[float, float] | None:
        """(offset mm, yaw deg) at time ``t``, or None in free air."""
        if self.kind == "free" or t < self.free_s:
            return None
        if self.kind == "edge":
            return self.offset_mm, self.yaw_deg % 360.0
        return self.offset_mm, (self.yaw_deg + self.yaw_rate_deg_s * (t - self.free_s)) % 360.0

    def vacuum_pa(self, t: float) -> np.ndarray:
        """Noise-free chamber vacuum (Pa, one per chamber) at time ``t``."""
        from smartcup.dataset.geometry import covered_fractions
        from smartcup.dataset.simulator import empirical_vacuum_pa

        pose = self.pose(t)
        f = (np.zeros(self.n_chambers) if pose is None else
             covered_fractions(pose[0], pose[1], self.radius_mm, self._cup.wall_offsets_deg))
        return empirical_vacuum_pa(f) * self._cup.gains

    def pressures_cpa(self, t: float) -> list[int]:
        """Absolute pressures (cPa, one per chamber) the chips are set to at time ``t``."""
        v = self.vacuum_pa(t) + self.noise_pa * self._rng.standard_normal(self.n_chambers)
        p = BOOT_P_CPA / 100.0 - v
        return [int(x) for x in np.clip(np.rint(p * 100.0), 0, FULL_SCALE_CPA)]


def parse_scene(text: str, seed: int = 0, chambers: int = N_CHAMBERS_PAPER) -> Scene:
    """``free`` | ``sweep`` | ``edge:OFFSET_MM:YAW_DEG`` -> Scene of a cup of ``chambers``
    chambers; SmartcupError otherwise."""
    parts = text.strip().split(":")
    if parts == ["free"]:
        return Scene("free", seed=seed, chambers=chambers)
    if parts == ["sweep"]:
        return Scene("sweep", seed=seed, chambers=chambers)
    if parts[0] == "edge" and len(parts) == 3:
        try:
            off, yaw = float(parts[1]), float(parts[2])
        except ValueError:
            off = yaw = math.nan
        if not (math.isfinite(off) and math.isfinite(yaw)) or not 0.0 <= off <= 20.0:
            raise SmartcupError(f"--scene {text}: edge:OFFSET_MM:YAW_DEG needs numbers, "
                                "offset 0..20 mm (the cup's diameter)")
        return Scene("edge", offset_mm=off, yaw_deg=yaw, seed=seed, chambers=chambers)
    raise SmartcupError(f"--scene {text}: expected free, sweep or edge:OFFSET_MM:YAW_DEG")


class _ReplyFilter:
    """Passes the board's bytes through unchanged except the frames that answer the
    proxy's own requests (seq 0: a SET_SIM_PRESSURE reply, or an error naming it)."""

    def __init__(self) -> None:
        self.held = bytearray()  # a 0x00 and what follows it, until its frame is judged
        self.in_frame = False
        self.held_at = 0.0
        self.dropped = 0

    @staticmethod
    def _ours(chunk: bytes) -> bool:
        try:
            fr = pr.decode_frame(chunk)
        except pr.ProtocolError:
            return False
        if fr.seq != 0:
            return False
        if fr.cmd == pr.CMD_SET_SIM_PRESSURE | pr.REPLY_FLAG:
            return True
        return (fr.cmd == pr.CMD_ERROR and len(fr.payload) == 2
                and fr.payload[1] == pr.CMD_SET_SIM_PRESSURE)

    def feed(self, data: bytes, now: float) -> bytes:
        out = bytearray()
        for b in data:
            if not self.held:
                if b == 0:
                    self.held.append(0)
                    self.held_at = now
                else:
                    out.append(b)
                continue
            if not self.in_frame:  # held == [0x00]
                if b == 0x01:
                    self.held.append(b)
                    self.in_frame = True
                elif b == 0:
                    out.append(0)  # a lone delimiter; hold the new one
                    self.held_at = now
                else:
                    out += self.held
                    out.append(b)
                    self.held.clear()
                continue
            if b == 0:  # end of the frame
                chunk = bytes(self.held[1:])
                if self._ours(chunk):
                    self.dropped += 1
                else:
                    out += self.held
                    out.append(0)
                self.held.clear()
                self.in_frame = False
            else:
                self.held.append(b)
                if len(self.held) > pr.MAX_ENCODED + 1:  # not a frame of ours
                    out += self.held
                    self.held.clear()
                    self.in_frame = False
        return bytes(out)

    def flush_stale(self, now: float, after: float = 0.2) -> bytes:
        """What has been held longer than ``after`` s (a frame cut off by the board)."""
        if self.held and now - self.held_at > after:
            out = bytes(self.held)
            self.held.clear()
            self.in_frame = False
            return out
        return b""


class _UserTracker:
    """Follows the device receiver's view of the user's bytes: inside a frame (0x01 in
    text state starts one, 0x00 ends it) nothing may be injected."""

    def __init__(self) -> None:
        self.in_frame = False
        self.last = 0.0
        self.split = pr.StreamSplitter()

    def feed(self, data: bytes, now: float) -> bool:
        """Returns True if the user sent a frame that sets the chips (pressures, faults)."""
        self.last = now
        for b in data:
            if self.in_frame:
                if b == 0:
                    self.in_frame = False
            elif b == 0x01:
                self.in_frame = True
        sets = False
        for it in self.split.feed(data):
            if isinstance(it, pr.Frame) and it.cmd in (pr.CMD_SET_SIM_PRESSURE,
                                                       pr.CMD_SET_FAULT):
                sets = True
        return sets

    def idle(self, now: float) -> bool:
        # the firmware drops a frame after 100 ms of silence (SC_RX_TIMEOUT_MS)
        return not self.in_frame or now - self.last > 0.15


def _open_board(url: str) -> tuple[int, socket.socket | None]:
    if url.startswith("socket://"):
        host, port = url.removeprefix("socket://").rsplit(":", 1)
        s = socket.create_connection((host, int(port)), timeout=10)
        s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        s.setblocking(False)
        return s.fileno(), s
    fd = os.open(url, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    tty.setraw(fd)
    return fd, None


def _read_ready(read: Callable[..., bytes], *args: int) -> bytes | None:
    """One non-blocking ``read(*args)`` of a link the selector reported: its bytes,
    ``b""`` where the link closed or failed (EOF or OSError), None where nothing was
    ready."""
    try:
        return read(*args)
    except BlockingIOError:
        return None
    except OSError:
        return b""


class SceneProxy:
    """See the module docstring. ``transport``: ``tcp`` (serves socket://127.0.0.1:PORT)
    or ``pty`` (serves /dev/pts/N)."""

    def __init__(self, board_url: str, scene: Scene, transport: str = "tcp",
                 rate_hz: float = 50.0, yield_s: float = 5.0) -> None:
        self.scene = scene
        self.period = 1.0 / rate_hz
        self.yield_s = yield_s
        self.board_fd, self._board_sock = _open_board(board_url)
        self.filter = _ReplyFilter()
        self.user = _UserTracker()
        self.injected = 0
        self._paused_until = 0.0
        self._user_sock: socket.socket | None = None
        self._listen: socket.socket | None = None
        self._master: int | None = None
        self._slave: int | None = None
        if transport == "pty":
            self._master, self._slave = os.openpty()
            tty.setraw(self._slave)
            attrs = termios.tcgetattr(self._slave)
            attrs[3] &= ~termios.ECHO
            termios.tcsetattr(self._slave, termios.TCSANOW, attrs)
            os.set_blocking(self._master, False)
            self.url = os.ttyname(self._slave)
        else:
            self._listen = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            self._listen.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            self._listen.bind(("127.0.0.1", 0))
            self._listen.listen(4)
            self._listen.setblocking(False)
            self.url = f"socket://127.0.0.1:{self._listen.getsockname()[1]}"
        self._t0 = time.monotonic()

    # -- plumbing
    def _board_write(self, data: bytes) -> None:
        view = memoryview(data)
        end = time.monotonic() + 2.0
        while view:
            try:
                n = os.write(self.board_fd, view)
            except BlockingIOError:
                n = 0
            if n == 0:
                if time.monotonic() > end:
                    raise SmartcupError("the board does not take input any more")
                time.sleep(0.0005)
            view = view[n:]

    def _user_write(self, data: bytes) -> None:
        if not data:
            return
        if self._user_sock is not None:
            try:
                self._user_sock.sendall(data)
            except OSError:
                self._drop_user()
        elif self._master is not None:
            with contextlib.suppress(BlockingIOError, OSError):
                os.write(self._master, data)  # nobody reading: the pty buffer drops it

    def _drop_user(self) -> None:
        if self._user_sock is not None:
            with contextlib.suppress(OSError):
                self._user_sock.close()
            self._user_sock = None
            self.user = _UserTracker()

    def inject(self, now: float) -> None:
        p = self.scene.pressures_cpa(now - self._t0)
        self._board_write(pr.encode_frame(pr.CMD_SET_SIM_PRESSURE, 0,
                                          spec.set_sim_pressure_struct(len(p)).pack(*p)))
        self.injected += 1

    def close(self) -> None:
        self._drop_user()
        for s in (self._listen, self._board_sock):
            if s is not None:
                with contextlib.suppress(OSError):
                    s.close()
        if self._board_sock is None:
            with contextlib.suppress(OSError):
                os.close(self.board_fd)
        for fd in (self._master, self._slave):
            if fd is not None:
                with contextlib.suppress(OSError):
                    os.close(fd)

    # -- the loop
    def serve(self, alive: Callable[[], bool] | None = None) -> None:
        """Runs until ``alive()`` (if given) returns False or the board goes away."""
        sel = selectors.DefaultSelector()
        sel.register(self.board_fd, selectors.EVENT_READ, "board")
        if self._listen is not None:
            sel.register(self._listen, selectors.EVENT_READ, "listen")
        if self._master is not None:
            sel.register(self._master, selectors.EVENT_READ, "master")
        next_inject = time.monotonic()
        while alive is None or alive():
            now = time.monotonic()
            if now >= next_inject:
                if now >= self._paused_until and self.user.idle(now):
                    self.inject(now)
                next_inject = max(next_inject + self.period, now)
            self._user_write(self.filter.flush_stale(now))
            for key, _ev in sel.select(max(0.0, min(next_inject - time.monotonic(), 0.05))):
                now = time.monotonic()
                if key.data == "board":
                    data = _read_ready(os.read, self.board_fd, 65536)
                    if data is None:
                        continue
                    if not data:
                        return  # the board's link closed: the emulator stopped
                    self._user_write(self.filter.feed(data, now))
                elif key.data == "listen":
                    assert self._listen is not None
                    try:
                        conn, _ = self._listen.accept()
                    except BlockingIOError:
                        continue
                    if self._user_sock is not None:
                        sel.unregister(self._user_sock)
                        self._drop_user()
                    conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                    conn.setblocking(False)
                    self._user_sock = conn
                    sel.register(conn, selectors.EVENT_READ, "user")
                else:
                    if key.data == "user":
                        assert self._user_sock is not None
                        data = _read_ready(self._user_sock.recv, 65536)
                    else:
                        data = _read_ready(os.read, key.fd, 65536)
                    if data is None:
                        continue
                    if not data:
                        if key.data == "user":
                            sel.unregister(key.fileobj)
                            self._drop_user()
                        else:
                            time.sleep(0.01)  # pty without a reader: nothing to forward
                        continue
                    if self.user.feed(data, now):
                        self._paused_until = now + self.yield_s
                    self._board_write(data)


__all__ = ["BOOT_P_CPA", "Scene", "SceneProxy", "parse_scene"]
