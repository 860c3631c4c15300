"""The committed policy header (firmware/include/policy/smartcup_model.h, the policy every
image carries by default) is the rendering of the committed policy file, byte for byte."""

from __future__ import annotations

from pathlib import Path

from smartcup.codegen.render_policy import POLICY_HEADER, main, policy_file_header
from smartcup.paths import firmware_dir
from smartcup.search.policy import default_policy_path


def test_the_committed_policy_header_is_fresh(capsys) -> None:
    committed = firmware_dir() / "include" / "policy" / "smartcup_model.h"
    assert POLICY_HEADER == "firmware/include/policy/smartcup_model.h"
    assert committed.read_text() == policy_file_header(default_policy_path()), (
        "firmware/include/policy/smartcup_model.h is stale: run "
        "python -m smartcup.codegen.render_policy")
    assert main(["--check", "--out", str(committed)]) == 0


def test_render_policy_writes_and_checks(tmp_path: Path, capsys) -> None:
    out = tmp_path / "p" / "smartcup_model.h"
    assert main(["--check", "--out", str(out)]) == 1
    assert main(["--out", str(out)]) == 0
    assert "#define SC_MODEL_POLICY 1" in out.read_text()
    assert main(["--check", "--out", str(out)]) == 0
    bad = tmp_path / "bad.json"
    bad.write_text("{}")
    capsys.readouterr()
    assert main(["--policy", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("smartcup: error:") and "Traceback" not in err
