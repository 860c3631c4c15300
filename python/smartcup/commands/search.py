"""``smartcup search``: closed-loop haptic search, simulated, as a benchmark.

Every (method, controller) cell runs the same seeded trials (worlds, cups, noise): the
cup starts at the world's pose and follows the controller until the method reports
SEALED or the step limit. The lab's plain controller with eq. 1 (the anchor) is always
a cell. Prints a table; --json writes the numbers, --plot a trajectory grid and box
plots. `--controller help` lists the controllers and their parameters (each one an
option --<controller>-<parameter>). See docs/search.md.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from smartcup.commands._common import add_doc_parser
from smartcup.commands.train import seed_type
from smartcup.errors import SmartcupError


def _opt(ctl: str, param: str) -> str:
    return f"--{ctl.replace('_', '-')}-{param.replace('_', '-')}"


def _dest(ctl: str, param: str) -> str:
    return f"ctl__{ctl}__{param}"


def register(sub: argparse._SubParsersAction) -> None:
    from smartcup.hil.launchers import add_device_arguments
    from smartcup.search.continuous import CONTROLLERS as CONTINUOUS_CONTROLLERS
    from smartcup.search.controllers import CONTROLLERS
    from smartcup.search.methods import METHOD_NAMES

    p = add_doc_parser(sub, "search", "closed-loop haptic search benchmark (simulated)",
                       __doc__)
    p.add_argument("--world", default="lab", metavar="edge|lab|FILE",
                   help="edge (plate edge), lab (the lab's random polygons) or a file of "
                   "WKT POLYGONs, one per line, mm (default: lab)")
    p.add_argument("--method", default="eq1,mlp", metavar="LIST",
                   help=f"comma list of {','.join(METHOD_NAMES)} (default: eq1,mlp)")
    p.add_argument("--controller", default=None, metavar="LIST",
                   help=f"comma list of {','.join(CONTROLLERS)}, or 'help' "
                   "(default: plain,probe); with --timing continuous of "
                   f"{','.join(CONTINUOUS_CONTROLLERS)} (default: all four)")
    p.add_argument("--timing", choices=("discrete", "continuous"), default="discrete",
                   help="discrete: up to --steps moves, one reading each (default); "
                   "continuous: the lab's continuous protocol (50 Hz ticks, 10 mm/s, "
                   "10 deg/s, 10 s, sensor 144 Hz averaged over 7 samples, sealed when "
                   "the open mouth area < 1e-3 mm^2; docs/search.md)")
    p.add_argument("--trials", type=int, default=100, help="trials per cell (default: 100)")
    p.add_argument("--steps", type=int, default=None,
                   help="step limit per trial (default: 100; discrete timing only)")
    p.add_argument("--step-mm", type=float, default=None, metavar="L",
                   help="cap every controller's move per step at L mm (its move-length "
                   "parameters lowered to L, every move clipped to L); the lab's script steps "
                   "0.5 mm (default: each controller's own)")
    p.add_argument("--radius-mm", type=float, default=5.0,
                   help="cup radius in mm (default: 5, the lab's)")
    p.add_argument("--seed", type=seed_type, default=0, help="seed (default: 0)")
    p.add_argument("--model", default=None, metavar="PATH",
                   help="MLP model file (default: the committed default model)")
    add_device_arguments(p, "search with", board_help="device methods: boot this emulated "
                         "board", port_help="device methods: an emulated board already "
                         "running at URL")
    p.add_argument("--sealed-vacuum-pa", type=float, default=30000.0,
                   help="vacuum of a sealed cup (default: 30000 Pa)")
    p.add_argument("--cup", default="0", metavar="SEED|cups:SEED|random|ideal",
                   help="the simulated cup: that of 'smartcup simulate --seed SEED' (default: "
                   "0, the cup the committed models were trained on), 'cups:SEED' that of "
                   "'smartcup simulate --cups 1 --seed SEED' (record --sim-cup SEED; 4 "
                   "chambers), 'random' (a fresh cup per trial) or 'ideal' (equal gains, no "
                   "wall errors or offsets: the lab's simulated cup)")
    p.add_argument("--chambers", type=_chambers_type, default=4, metavar="N",
                   help="chambers of the simulated cup, 3..8 (default: 4); the MLP methods "
                   "need a model of N inputs (default for 3 and 6: the committed cups model "
                   "of that count)")
    p.add_argument("--policy", default=None, metavar="PATH",
                   help="methods policy, policy_int: the search policy file (default: the "
                   "committed python/smartcup/data/search_policy.json)")
    p.add_argument("--train-policy", default=None, metavar="OUT",
                   help="train a search policy (DAgger from the oracle, lab polygons, cup 0, "
                   "--trials rollouts per iteration, --seed the training seed), write it to "
                   "OUT and exit (docs/search.md)")
    p.add_argument("--json", default=None, metavar="PATH", help="write the cells as JSON")
    p.add_argument("--plot", default=None, metavar="PNG",
                   help="write a trajectory grid to PNG and box plots beside it "
                   "(<name>_box.png)")
    g = p.add_argument_group("controller parameters")
    for name, cls in CONTROLLERS.items():
        for param, default, hlp in cls.params():
            typ = str if isinstance(default, str) else float
            g.add_argument(_opt(name, param), dest=_dest(name, param), type=typ, default=None,
                           metavar="V", help=f"{name}: {hlp} (default: {default})")
    p.set_defaults(func=run)


def _chambers_type(text: str) -> int:
    from smartcup.commands.simulate import chambers_type

    return chambers_type(text)


def _split(text: str, what: str) -> list[str]:
    items = [t.strip() for t in text.split(",") if t.strip()]
    if not items:
        raise SmartcupError(f"--{what} needs at least one name")
    seen: list[str] = []
    for t in items:
        if t not in seen:
            seen.append(t)
    return seen


def run(args: argparse.Namespace) -> int:
    from smartcup.search.continuous import CONTROLLERS as CONTINUOUS_CONTROLLERS
    from smartcup.search.continuous import ContinuousParams
    from smartcup.search.controllers import CONTROLLERS, controllers_help, make_controller
    from smartcup.search.methods import METHOD_NAMES

    if args.controller is not None and args.controller.strip() == "help":
        if args.timing == "continuous":
            from smartcup.search.continuous import controllers_help as continuous_help

            print(continuous_help())
        else:
            print(controllers_help())
        return 0
    if args.train_policy is not None:
        return _train_policy(args)
    continuous = ContinuousParams() if args.timing == "continuous" else None
    methods = _split(args.method, "method")
    known = CONTINUOUS_CONTROLLERS if continuous is not None else CONTROLLERS
    default_ctl = ",".join(CONTINUOUS_CONTROLLERS) if continuous is not None else "plain,probe"
    controllers = _split(default_ctl if args.controller is None else args.controller,
                         "controller")
    for m in methods:
        if m not in METHOD_NAMES:
            raise SmartcupError(f"unknown method {m!r} (known: {', '.join(METHOD_NAMES)})")
    for c in controllers:
        if c not in known:
            if continuous is not None:
                raise SmartcupError(f"unknown continuous controller {c!r} (known: "
                                    f"{', '.join(known)})")
            raise SmartcupError(f"unknown controller {c!r} (known: {', '.join(CONTROLLERS)}; "
                                "--controller help lists them)")
    if args.trials < 1:
        raise SmartcupError("--trials must be >= 1")
    if continuous is not None and (args.steps is not None or args.step_mm is not None):
        raise SmartcupError("--steps and --step-mm apply to --timing discrete (the continuous "
                            "protocol lasts 10 s at 10 mm/s)")
    if args.steps is None:
        args.steps = 100
    if args.steps < 1:
        raise SmartcupError("--steps must be >= 1")
    if not (args.radius_mm > 0 and args.radius_mm < 1000):
        raise SmartcupError("--radius-mm must be in (0, 1000)")
    if not args.sealed_vacuum_pa > 0:
        raise SmartcupError("--sealed-vacuum-pa must be > 0")
    if args.step_mm is not None and not (math.isfinite(args.step_mm) and args.step_mm > 0):
        raise SmartcupError("--step-mm must be a number > 0")
    ideal = args.cup == "ideal"
    pop_cup = None
    if args.cup in ("random", "ideal"):
        cup_seed = None
    elif args.cup.startswith("cups:"):
        from smartcup.dataset.simulator import population_cup_drawn

        try:
            cup_seed = seed_type(args.cup[5:])
        except argparse.ArgumentTypeError as exc:
            raise SmartcupError(f"--cup cups:SEED: {exc}") from None
        if getattr(args, "chambers", 4) != 4:
            raise SmartcupError("--cup cups:SEED is a 4-chamber cup; drop --chambers")
        pop_cup = population_cup_drawn(cup_seed)[1]
    else:
        try:
            cup_seed = seed_type(args.cup)
        except argparse.ArgumentTypeError as exc:
            raise SmartcupError(f"--cup: {exc} (or 'random' or 'ideal')") from None
    device = [m for m in methods if m.startswith("device")]
    if device and not (args.board or args.port):
        raise SmartcupError(f"method {device[0]} needs --board B or --port URL")
    if (args.board or args.port) and not device:
        raise SmartcupError("--board/--port apply to the device methods only")
    # the anchor: the lab's plain (continuous: greedy) controller with eq. 1, always measured
    if "eq1" not in methods:
        methods.insert(0, "eq1")
    anchor_ctl = "greedy" if continuous is not None else "plain"
    if anchor_ctl not in controllers:
        controllers.insert(0, anchor_ctl)
    params: dict[str, dict[str, Any]] = {}
    for name, cls in CONTROLLERS.items():
        for param, _d, _h in cls.params():
            v = getattr(args, _dest(name, param))
            if v is not None:
                if continuous is not None:
                    raise SmartcupError(f"{_opt(name, param)}: controller parameters apply "
                                        "to --timing discrete")
                if name not in controllers:
                    raise SmartcupError(f"{_opt(name, param)} given but controller {name} "
                                        "is not run")
                params.setdefault(name, {})[param] = v
    for c in controllers if continuous is None else ():
        ctl = make_controller(c, **params.get(c, {}))
        if args.step_mm is not None:
            ctl.cap_step(args.step_mm)
        if ctl.step_length() > 1.0 + 1e-9:
            print(f"# note: {c} may travel {ctl.step_length():.3g} mm per step "
                  "(more than the benchmark's 1 mm)", file=sys.stderr)

    from smartcup.search.worlds import WorldSource

    world = WorldSource(args.world, args.radius_mm)
    n_ch = getattr(args, "chambers", 4)
    model, model_path = _load_model(args.model, n_ch, methods)

    from tqdm import tqdm

    from smartcup.search.methods import close_sources, make_sources
    from smartcup.search.physics import PhysicsParams
    from smartcup.search.runner import device_agreement, format_table, run_benchmark

    if args.policy is not None and not any(m.startswith("policy") for m in methods):
        raise SmartcupError("--policy applies to the methods policy and policy_int only")
    if n_ch != 4 and any("policy" in m for m in methods):
        from smartcup.search.policy import CHAMBERS as POLICY_CHAMBERS

        raise SmartcupError(f"--chambers {n_ch}: the search policy reads {POLICY_CHAMBERS} "
                            "chambers; the policy methods run on a 4-chamber cup only")
    if args.policy is not None and "device_policy" in methods:
        raise SmartcupError("device_policy runs the policy of the firmware image (the "
                            "committed one): drop --policy")
    sources = make_sources(methods, model, model_path=model_path, board=args.board,
                           url=args.port, policy_path=args.policy)
    if continuous is not None:
        from smartcup.search.methods import DevicePolicySource
        from smartcup.search.policy import CONTINUOUS_HOLD_TICKS, PolicySource

        for src in sources:
            if isinstance(src, (PolicySource, DevicePolicySource)):
                src.hold = CONTINUOUS_HOLD_TICKS
    try:
        total = len(sources) * len(controllers) * args.trials
        with tqdm(total=total, desc="search", unit="trial", leave=False,
                  disable=None) as bar:
            cells = run_benchmark(world, sources, controllers, params, args.trials,
                                  args.steps, args.seed, progress=bar.update,
                                  physics=PhysicsParams(sealed_vacuum_pa=args.sealed_vacuum_pa,
                                                        cup_seed=cup_seed, ideal_cup=ideal,
                                                        n_chambers=n_ch, cup=pop_cup),
                                  step_cap_mm=args.step_mm, continuous=continuous)
    finally:
        close_sources(sources)
    if continuous is None:
        limit = f"{args.steps} steps"
    else:
        c = continuous
        limit = (f"continuous: {c.control_hz:g} Hz ticks, {c.speed_mm_s:g} mm/s, "
                 f"{c.yaw_rate_deg_s:g} deg/s, {c.duration_s:g} s, sensor {c.sensor_hz:g} Hz "
                 f"mean of {c.moving_average}, sealed below {c.success_open_mm2:g} mm^2 open")
    print(f"world {args.world}, radius {args.radius_mm:g} mm, {limit}, "
          f"seed {args.seed}, model {model_path}, cup {_cup_label(args.cup)}"
          + ("" if n_ch == 4 else f", {n_ch} chambers")
          + ("" if args.step_mm is None else f", steps capped at {args.step_mm:g} mm"))
    print(format_table(cells, "steps" if continuous is None else "ticks"))
    agreement = device_agreement(cells)
    for a in agreement:
        print(f"{a['device']} vs {a['reference']} ({a['controller']}): {a['identical']} of "
              f"{a['trials']} trials identical step for step")
    if args.json:
        from smartcup.model.modelfile import atomic_write_bytes

        doc = {"world": args.world, "radius_mm": args.radius_mm, "steps_limit": args.steps,
               "seed": args.seed, "cells": [c.summary() for c in cells],
               "cup": args.cup, "step_cap_mm": args.step_mm}
        if n_ch != 4:
            doc["chambers"] = n_ch
        if continuous is not None:
            doc["steps_limit"] = continuous.ticks
            doc["timing"] = "continuous"
            doc["continuous"] = continuous.as_dict()
        if agreement:
            doc["device_agreement"] = agreement
        atomic_write_bytes(args.json, (json.dumps(doc, indent=2) + "\n").encode())
    if args.plot:
        from smartcup.search.plots import boxplot_png, trajectory_png
        from smartcup.search.runner import plot_trials

        plot = Path(args.plot)
        trajectory_png(plot_trials(cells), plot,
                       title=f"world {args.world}, R = {args.radius_mm:g} mm")
        boxplot_png(cells, plot.with_name(plot.stem + "_box.png"),
                    title=f"world {args.world}, {args.trials} trials per cell")
    return 0


def _train_policy(args: argparse.Namespace) -> int:
    from smartcup.search.policy import save_policy
    from smartcup.search.policy_train import TrainConfig, train_policy

    if args.trials < 1:
        raise SmartcupError("--trials must be >= 1")
    if Path(args.train_policy).is_dir():
        raise SmartcupError(f"{args.train_policy}: is a directory; give a file name to write")
    cfg = TrainConfig(seed=args.seed, trials=args.trials)  # rollouts per DAgger iteration
    pol = train_policy(cfg, log=lambda s: print(s, file=sys.stderr, flush=True))
    save_policy(pol, args.train_policy)
    print(f"wrote {args.train_policy} ({pol.training['readings']} readings)")
    return 0


def _cup_label(cup: str) -> str:
    if cup == "ideal":
        return "ideal (the lab's: equal gains, no wall errors or offsets)"
    if cup == "random":
        return "random (a fresh simulated cup per trial)"
    if cup.startswith("cups:"):
        return (f"{cup} (the simulated cup of 'smartcup simulate --cups 1 --seed "
                f"{cup[5:]}')")
    return f"{cup} (the simulated cup of 'smartcup simulate --seed {cup}')"


def _load_model(path: str | None, n_chambers: int = 4,
                methods: list[str] | None = None) -> tuple[Any, str]:
    """The model file (default: the committed default model; for 3 or 6 chambers the
    committed cups model of that count); its inputs must be the chamber count when a
    method runs the MLP."""
    from smartcup.model.modelfile import load_model
    from smartcup.paths import default_model_for, default_model_path
    from smartcup.search.methods import METHODS

    if path is None and n_chambers != 4:
        cand = default_model_for(n_chambers)
        if cand is None:
            if any(METHODS[m][1] == "mlp" for m in methods or []):
                raise SmartcupError(f"--chambers {n_chambers}: no committed model of "
                                    f"{n_chambers} inputs; pass --model PATH (e.g. from "
                                    f"'smartcup train --task search --chambers "
                                    f"{n_chambers}') or run --method eq1")
            cand = default_model_path()  # eq. 1 only: the model is not run
        path = str(cand)
    p = path or str(default_model_path())
    model = load_model(p)
    mlp = [m for m in methods or [] if METHODS[m][1] == "mlp"]
    if mlp and model.inputs != n_chambers:
        raise SmartcupError(f"{p}: the model has {model.inputs} inputs; method {mlp[0]} "
                            f"on a {n_chambers}-chamber cup needs {n_chambers}")
    return model, p
