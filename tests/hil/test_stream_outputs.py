"""``smartcup stream`` / ``demo`` argument and output errors, without a board: a failed
plot render in the worker thread is one clean error naming the user's path, --seed is
range-checked like every other --seed."""

from __future__ import annotations

import pytest

from smartcup.errors import SmartcupError
from smartcup.hil.streaming import NAN, CsvSink, PlotSink, StreamRow


def row(t: float) -> StreamRow:
    return StreamRow(t, (101000.0, 101100.0, 101200.0, 101300.0), 10.0, 12.0, 0, None, None,
                     NAN)


def test_plot_error_in_the_render_thread_is_one_line_naming_the_path(tmp_path, capfd):
    target = tmp_path / "x.png"
    target.mkdir()  # the final rename onto it fails inside the worker thread
    sink = PlotSink(target, interval_s=0.0)
    sink.add(row(0.0))
    assert sink._worker is not None
    sink._worker.join()
    with pytest.raises(SmartcupError) as ei:
        sink.add(row(0.1))
    msg = str(ei.value)
    assert msg == f"{target}: cannot write the plot (Is a directory)"
    assert ".tmp.png" not in msg and not list(tmp_path.glob("*.tmp.png"))
    with pytest.raises(SmartcupError, match="cannot write the plot"):
        sink.close()
    assert "Traceback" not in capfd.readouterr().err  # nothing from threading's excepthook


def test_outputs_create_their_directories(tmp_path):
    csv = CsvSink(tmp_path / "a" / "b" / "s.csv")
    csv.add(row(0.0))
    csv.close()
    assert (tmp_path / "a" / "b" / "s.csv").read_text().count("\n") == 2
    plot = PlotSink(tmp_path / "c" / "d" / "x.png")
    plot.add(row(0.0))
    plot.close()
    assert (tmp_path / "c" / "d" / "x.png").stat().st_size > 0


def test_output_under_a_file_is_a_clean_error(tmp_path):
    (tmp_path / "f").write_text("")
    with pytest.raises(SmartcupError, match=r"f/s\.csv: cannot create the CSV's directory"):
        CsvSink(tmp_path / "f" / "s.csv")
    with pytest.raises(SmartcupError, match=r"f/x\.png: cannot create the plot's directory"):
        PlotSink(tmp_path / "f" / "x.png")


@pytest.mark.parametrize("cmd", [["stream", "--board", "emu-arm", "--seed"], ["demo", "--cup"]])
def test_seed_is_range_checked(capsys, cmd):
    """stream: was a numpy ValueError traceback; demo: its cup's seed, range-checked too."""
    from smartcup.cli import main

    try:
        code = main([*cmd, "-1"])
    except SystemExit as exc:  # argparse usage errors exit from parse_args
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and err.startswith("smartcup: error: ")
    assert "seed -1 outside 0..2**63-1" in err and f"smartcup {cmd[0]} --help" in err
