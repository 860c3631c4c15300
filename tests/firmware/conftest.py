"""Fixtures of the firmware tests."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from smartcup.hil.hostport import HostFirmware


@pytest.fixture(scope="module")
def fw() -> Iterator[HostFirmware]:
    """One host image under ASan + UBSan per test module, on a pty; afterwards it must
    still run and have no sanitizer report."""
    with HostFirmware("pty", sanitize=True) as f:
        yield f
        assert f.alive(), f.stderr_text()
        assert not f.sanitizer_report(), f.sanitizer_report()
