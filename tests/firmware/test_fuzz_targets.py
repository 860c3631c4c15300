"""libFuzzer targets of the firmware (firmware/fuzz/, built by firmware/mk/fuzz.mk on the
host port with ASan + UBSan): each runs for a bounded time in CI and must finish without
a crash, sanitizer report, invariant violation, leak or timeout. A mutated firmware tree
shows the harness does catch an off-by-one in the receiver, a stale reading reported as
fresh and a missing length check. The same targets built for 3- and 6-chamber images (the
committed cups3 / cups6 models' headers) pass the seed corpus and a short run; the
6-chamber build catches the same mutants.

SMARTCUP_FUZZ_SECONDS (default 40) sets the time per target on the 4-chamber image,
SMARTCUP_FUZZ_SECONDS_N (default 4) on the 3- and 6-chamber images."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from smartcup.hil.launchers import model_header_dir
from smartcup.paths import data_dir, firmware_dir

FW = firmware_dir()
TARGETS = ("fuzz_frame", "fuzz_dispatch")
SECONDS = int(os.environ.get("SMARTCUP_FUZZ_SECONDS", "40"))
SECONDS_N = int(os.environ.get("SMARTCUP_FUZZ_SECONDS_N", "4"))
#: chamber counts whose images the targets are also built for (cupsN_model.json)
OTHER_N = (3, 6)
ENV = dict(os.environ, ASAN_OPTIONS="detect_leaks=1:abort_on_error=1",
           UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1")


def _need_clang() -> None:
    if shutil.which("clang") is None:
        pytest.fail("clang not installed (Debian: clang libclang-rt-14-dev; see .ci/setup)")


def _build(fw: Path, build: Path, mutants: tuple[str, ...] = (), n: int = 4
           ) -> dict[str, Path]:
    args = ["make", "-s", "-C", str(fw), "fuzz", f"BUILD={build}",
            f"TEST_MUTANTS={' '.join(mutants)}"]
    if n != 4:
        hdr = model_header_dir(data_dir() / f"cups{n}_model.json")
        assert hdr is not None
        args.append(f"MODEL_HEADER_DIR={hdr}")
    res = subprocess.run(args, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, (res.stdout + res.stderr)[-3000:]
    return {t: build / "fuzz" / t for t in TARGETS}


@pytest.fixture(scope="module")
def fuzzers(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    _need_clang()
    return _build(FW, tmp_path_factory.mktemp("fuzzbuild"))


def _run(exe: Path, args: list[str], cwd: Path, timeout: float) -> tuple[int, str]:
    res = subprocess.run([str(exe), *args], cwd=cwd, capture_output=True, text=True,
                         timeout=timeout, env=ENV)
    return res.returncode, res.stdout + res.stderr


def test_every_command_has_a_seed() -> None:
    """The committed corpus holds a valid frame of every request of docs/protocol.md."""
    names = {p.name for p in (FW / "fuzz" / "corpus" / "fuzz_frame").iterdir()}
    for cmd in ("ping", "info", "tare", "predict", "sample", "set_sim_pressure",
                "set_fault", "selftest", "stream_start", "stream_stop", "trace",
                "set_deadband"):
        assert any(n.startswith(cmd) for n in names), cmd
    for t in TARGETS:
        assert len(list((FW / "fuzz" / "corpus" / t).iterdir())) >= 30


@pytest.mark.parametrize("target", TARGETS)
def test_seed_corpus_passes(fuzzers: dict[str, Path], target: str, tmp_path: Path) -> None:
    rc, out = _run(fuzzers[target], ["-runs=0", str(FW / "fuzz" / "corpus" / target)],
                   tmp_path, 120)
    assert rc == 0, out[-3000:]
    assert "Done" in out


def _bounded_run(exe: Path, target: str, seconds: int, tmp_path: Path) -> None:
    corpus = tmp_path / "corpus"
    shutil.copytree(FW / "fuzz" / "corpus" / target, corpus)
    rc, out = _run(exe,
                   [f"-max_total_time={seconds}", "-timeout=10", "-rss_limit_mb=2048",
                    "-print_final_stats=1", f"-artifact_prefix={tmp_path}/", str(corpus)],
                   tmp_path, seconds + 120)
    artifacts = [p.name for p in tmp_path.iterdir()
                 if p.name.startswith(("crash-", "leak-", "timeout-", "oom-"))]
    assert rc == 0 and not artifacts, f"finding {artifacts}:\n{out[-4000:]}"
    assert "ERROR:" not in out and "invariant violated" not in out
    execs = int(re.search(r"stat::number_of_executed_units:\s*(\d+)", out).group(1))
    cov = re.findall(r"cov: (\d+) ft: (\d+)", out)[-1]
    print(f"{exe.parent.parent.name} {target}: {execs} executions in {seconds} s, "
          f"cov {cov[0]} ft {cov[1]}")
    assert execs > 1000


@pytest.mark.parametrize("target", TARGETS)
def test_fuzz_bounded_run(fuzzers: dict[str, Path], target: str, tmp_path: Path) -> None:
    _bounded_run(fuzzers[target], target, SECONDS, tmp_path)


@pytest.fixture(scope="module", params=OTHER_N, ids=lambda n: f"{n}ch")
def fuzzers_n(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
              ) -> tuple[int, dict[str, Path]]:
    _need_clang()
    n = int(request.param)
    return n, _build(FW, tmp_path_factory.mktemp(f"fuzz{n}ch"), n=n)


@pytest.mark.parametrize("target", TARGETS)
def test_n_chamber_targets_seeds_and_short_run(fuzzers_n: tuple[int, dict[str, Path]],
                                               target: str, tmp_path: Path) -> None:
    """The oracle of an n-chamber image: records, text lines, TARE, SET_MUX of N."""
    _n, exes = fuzzers_n
    rc, out = _run(exes[target], ["-runs=0", str(FW / "fuzz" / "corpus" / target)],
                   tmp_path, 120)
    assert rc == 0 and "Done" in out, out[-3000:]
    _bounded_run(exes[target], target, SECONDS_N, tmp_path)


# ---- the harness catches real bugs -----------------------------------------------------

#: Test-only compile switches of the firmware, each a deliberate bug:
#: SC_TEST_RX_OVERRUN    the receiver's buffer-full test off by one (writes past rx_buf);
#: SC_TEST_STALE_BUSY    a busy-timeout chamber reports its last (stale) counts as fresh;
#: SC_TEST_PREDICT_NO_LENGTH_CHECK  PREDICT without its exact-length check.
MUTANTS = ("SC_TEST_RX_OVERRUN", "SC_TEST_STALE_BUSY", "SC_TEST_PREDICT_NO_LENGTH_CHECK")


@pytest.fixture(scope="module", params=(4, 6), ids=lambda n: f"{n}ch")
def mutated(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
            ) -> dict[str, Path]:
    _need_clang()
    n = int(request.param)
    return _build(FW, tmp_path_factory.mktemp(f"mutant{n}ch"), MUTANTS, n=n)


@pytest.mark.parametrize(("target", "seed", "expect"), [
    ("fuzz_frame", "oversize", r"out of bounds|global-buffer-overflow"),
    ("fuzz_dispatch", "fault_t2_f2", r"invariant violated"),
    ("fuzz_dispatch", "predict_short", r"heap-buffer-overflow"),
])
def test_harness_catches_mutants(mutated: dict[str, Path], target: str, seed: str,
                                 expect: str, tmp_path: Path) -> None:
    rc, out = _run(mutated[target], [str(FW / "fuzz" / "corpus" / target / seed)], tmp_path, 60)
    assert rc != 0 and re.search(expect, out), out[-3000:]
