"""The committed model files: what each was trained on, its job and its measured figures,
each with the command that prints it (``smartcup evaluate --about``; docs/calibration.md,
"The shipped models", holds the same table)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Figure:
    text: str  # the measured figure
    command: str  # the command that prints it


@dataclass(frozen=True)
class ShippedModel:
    file: str  # under python/smartcup/data/
    job: str
    trained_on: str
    figures: tuple[Figure, ...]


_FRESH = ("smartcup simulate --cups 96 --seed S --out fresh_S.csv  (S = 8, 9, 10, 12, 13); "
          "python benchmarks/cups_goals.py --model python/smartcup/data/default_model.json "
          "--test fresh_8.csv fresh_9.csv fresh_10.csv fresh_12.csv fresh_13.csv")

SHIPPED: tuple[ShippedModel, ...] = (
    ShippedModel(
        "default_model.json",
        "THE 4-chamber default: what predict, verify, stream, record, calibrate, search, flash "
        "and export use unless told otherwise, and the firmware's committed header; the base "
        "that calibrate adapts to one cup",
        "the sweeps of 800 simulated cups (simulate --cups 800 --seed 11, 640 trained on) plus "
        "100,000 search readings of cup 0 (train --task sweep+search, seed 1)",
        (Figure("480 fresh cups: MLP 13.31 deg vs eq. 1 14.94 deg (10.85 % below), below eq. 1 "
                "on 436 (90.8 %); integer within 0.033 deg of float per cup", _FRESH),
         Figure("calibrated from 72 poses at one offset, 60 cups: 12.06 deg vs the cup's own "
                "full-sweep model 10.79 (11.7 % above), eq. 1 14.86",
                "python benchmarks/cups_goals.py --model python/smartcup/data/default_model.json"
                " --calib-cups 60 --own-cache own60.json"),
         Figure("lab polygons, plain controller, seeds 0-3: 78.3, 79.0, 80.4, 82.8 % sealed "
                "(eq. 1 42.3, 43.4, 42.6, 41.1 %); trek 96.8, 95.9, 96.5, 96.1 %",
                "smartcup search --world lab --method mlp --controller plain,trek --seed S "
                "--trials 500  (S = 0..3)")),
    ),
    ShippedModel(
        "paper_model.json",
        "the paper's reproduction (its table); not a default",
        "the default simulated sweep, smartcup simulate --seed 0 (25,273 samples, 80/20 by "
        "sample, train seed 0)",
        (Figure("its validation split: eq. 1 20.86 deg, MLP 17.11 deg, integer MLP 17.10 deg "
                "(paper 20.49 / 17.23)",
                "smartcup simulate && smartcup evaluate --model "
                "python/smartcup/data/paper_model.json"),),
    ),
    ShippedModel(
        "cups_model.json",
        "the 4-chamber member of the cups recipe (sweeps of many cups only), beside "
        "cups3_model.json and cups6_model.json: the 4-chamber row of the n-chamber benchmark",
        "the sweeps of 400 simulated cups (simulate --cups 400 --seed 11, split by cup)",
        (Figure("288 fresh cups (populations 8, 9, 10): MLP 13.16 deg vs eq. 1 14.91 deg "
                "(11.7 % below), below eq. 1 on 261 (90.6 %)",
                "python benchmarks/nchamber_cups.py"),),
    ),
    ShippedModel(
        "cups3_model.json",
        "the 3-chamber default (search --chambers 3)",
        "the sweeps of 1,600 simulated 3-chamber cups (docs/usage.md)",
        (Figure("288 fresh cups: MLP 19.96 deg vs eq. 1 22.02 deg (9.4 % below), below eq. 1 "
                "on 248 (86.1 %)", "python benchmarks/nchamber_cups.py"),),
    ),
    ShippedModel(
        "cups6_model.json",
        "the 6-chamber default (search --chambers 6)",
        "the sweeps of 400 simulated 6-chamber cups (docs/usage.md)",
        (Figure("288 fresh cups: MLP 8.73 deg vs eq. 1 10.71 deg (18.5 % below), below eq. 1 "
                "on 285 (99.0 %)", "python benchmarks/nchamber_cups.py"),),
    ),
    ShippedModel(
        "search_policy.json",
        "the search policy (search --method policy, policy_int; docs/search.md, \"The search "
        "policy\"): not a direction model, its own file kind",
        "DAgger rollouts on the lab polygons with cup 0, seeds 1000-1011 (search "
        "--train-policy OUT --trials 800 --seed 0)",
        (Figure("lab polygons, cup 0, seeds 0-3 x 500 trials, of the 1,640 that do not start "
                "sealed: 93.2 % sealed within 100 steps of 1 mm (integer 93.0, mlp/trek 95.6), "
                "88.8 % at 0.5 mm (integer 87.1, mlp/trek 87.0)",
                "python benchmarks/search_policy_goals.py"),),
    ),
)


def about_lines(data_files: set[str]) -> list[str]:
    """The listing, for the shipped files present in ``data_files`` (file names)."""
    lines: list[str] = []
    for m in SHIPPED:
        if m.file not in data_files:
            continue
        lines += [m.file, f"  job:        {m.job}", f"  trained on: {m.trained_on}"]
        for f in m.figures:
            lines += [f"  measured:   {f.text}", f"              ({f.command})"]
    return lines
