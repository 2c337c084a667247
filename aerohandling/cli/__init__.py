"""The ``aerohandling`` command line. Subcommands are thin: parse, call the library, print.

Building the parser imports no numerical module (no numpy, scipy, torch, casadi, numba,
matplotlib; ``tests/test_cli.py`` checks): ``--help`` and ``--version`` answer at interpreter
speed (``benchmarks/bench_cli.py``) and each command imports what it runs. Durations the
commands print are wall time of the whole command, from :func:`main` on.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from aerohandling import __version__
from aerohandling.core.argtypes import int_at_least, key_value, positive
from aerohandling.core.catalog import shipped_names


def _elapsed(args: argparse.Namespace) -> float:
    """Seconds since :func:`main` began: the whole command (imports, run, report)."""
    return time.perf_counter() - args.started


def _cmd_demo(args: argparse.Namespace) -> int:
    import numpy as np

    from .demo import format_figures, run_demo

    if args.speed_kmh is not None and not 3.6 <= args.speed_kmh <= 288.0:
        raise ValueError(
            f"--speed-kmh must be within [3.6, 288] km/h (the plant's 1-80 m/s), got "
            f"{args.speed_kmh:g}"
        )
    res = run_demo(
        vehicle=args.vehicle,
        speed=None if args.speed_kmh is None else args.speed_kmh / 3.6,
        duration=args.duration,
        step_angle=np.radians(args.step_deg),
    )
    print(
        f"aerohandling {__version__} plant demo: {args.vehicle}, {args.duration:g} s, "
        f"steering-wheel step of {args.step_deg:g} deg at t = 1 s (nonlinear tyres, RK4)"
    )
    print(format_figures(res.figures))
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    if args.ratings:
        from aerohandling.evaluation.hil.cli import cmd_ratings

        return cmd_ratings(args)
    from aerohandling.evaluation.evaluate import DEFAULT_OUT, evaluate, verdict_table

    exports = tuple(e for e in args.export.split(",") if e) if args.export else ()
    summary = evaluate(
        campaign=args.campaign,
        out=args.out or DEFAULT_OUT,
        backend=args.backend,
        workers=args.workers,
        ray_address=args.ray_address,
        progress=not args.no_progress,
        exports=exports,
        series=args.export_series,
        wait=args.wait,
    )
    out = args.out or DEFAULT_OUT
    c = summary["run_counts"]
    print(
        f"campaign {summary['campaign']}: {c['ran']} runs done, {c['skipped']} resumed from the "
        f"store, {c['terminated']} left the lane; {_elapsed(args):.1f} s"
    )
    if summary.get("kernels_compiled"):
        print(f"first run on this machine: compiled the numba kernels in "
              f"{summary['kernel_warmup_s']:.1f} s (cached: later runs and every worker load "
              "them)")  # fmt: skip
    print(verdict_table(summary))
    files = [f"{out}/summary.json", f"{out}/report.html", f"{out}/results.sqlite"]
    files += [f"{out}/metrics.{e}" for e in exports]
    if args.export_series != "none":
        files.append(f"{out}/traces/ (time series: --export-series {args.export_series})")
    print(f"wrote {', '.join(files)}")
    return 0


def _cmd_identify(args: argparse.Namespace) -> int:
    from aerohandling.identification import run_identify

    ident = run_identify(
        args.data, args.model, args.out, max_steps=args.max_steps, progress=not args.no_progress
    )
    print(ident.summary())
    wrote = [f"{args.out}/identification.json", f"{args.out}/report.html"]
    if (Path(args.out) / "identified_vehicle.yaml").is_file():
        wrote.append(f"{args.out}/identified_vehicle.yaml (a vehicle file: env vehicle=PATH)")
    print(f"wrote {', '.join(wrote[:-1])} and {wrote[-1]} ({_elapsed(args):.1f} s)")
    return 0


def _add_identify(sub: argparse._SubParsersAction) -> None:
    from aerohandling.identification.models import MODELS

    ident = sub.add_parser(
        "identify",
        help="fit a model to measured data, trace the residual to missing effects",
        description="Fit MODEL to a measurement bundle (docs/data_formats.md §1), diagnose the "
        "residual, add the effects it calls for and report the error before and after: writes "
        "DIR/identification.json (§2) and DIR/report.html; nothing is written for a refused "
        "bundle. Models: "
        + "; ".join(f"{m} ({s.kind}): {s.description}" for m, s in MODELS.items()),
    )
    ident.add_argument("data", help="bundle NAME.csv or NAME.csv.gz (sidecar NAME.json beside it)")
    ident.add_argument("--model", required=True, choices=list(MODELS), help="base model")
    ident.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    ident.add_argument("--max-steps", type=int, default=8, help="most effects to add (default 8)")
    _add_no_progress(ident)
    ident.set_defaults(func=_cmd_identify)


def _add_no_progress(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--no-progress",
        action="store_true",
        help="no progress bar (bars go to stderr, and only when it is a terminal)",
    )


def _count(text: str) -> int:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a count such as 3e6, got {text!r}") from None
    if not (v >= 1 and v == int(v)):
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1, got {text}")
    return int(v)


def _layers(text: str) -> tuple[int, ...]:
    try:
        widths = tuple(int(w) for w in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected widths such as 64,64, got {text!r}") from None
    if not widths or min(widths) < 1:
        raise argparse.ArgumentTypeError(f"layer widths must be >= 1, got {text!r}")
    return widths


def _group(text: str) -> tuple[int, dict[str, object]]:
    cars, sep, rest = text.partition(":")
    try:
        k = int(cars)
    except ValueError:
        k = 0
    if not sep or k < 1 or not rest:
        raise argparse.ArgumentTypeError(
            f"expected CARS:KEY=VALUE[,KEY=VALUE...], e.g. 8:scenario=crosswind_gust, got {text!r}"
        )
    return k, dict(key_value(kv) for kv in rest.split(","))


def _check_output_file(path: str, what: str) -> None:
    """A file to be written: not a folder, in a folder that can be written."""
    from pathlib import Path

    from aerohandling.core.files import check_writable_dir

    if Path(path).is_dir():
        raise ValueError(f"{what} {path} is a folder: name a file such as {path}/policy.onnx")
    check_writable_dir(Path(path).parent, f"{what} {path}: the folder")


def _cmd_train(args: argparse.Namespace) -> int:
    if args.export_onnx or args.policy:
        if not args.export_onnx:
            raise ValueError("--policy only goes with --export-onnx OUT.onnx")
        _check_output_file(args.export_onnx, "--export-onnx")
        from aerohandling.drivers.onnx_export import main_export

        print(main_export(args.export_onnx, args.policy))
        return 0
    from aerohandling.drivers.training import RewardShaping, TrainConfig, timesteps_text, train

    env_options = dict(args.env_option or [])
    for key, value in (
        ("configuration", args.configuration),
        ("tyre_model", args.tyre_model),
        ("initial_offset_std", args.initial_offset_std),
        ("initial_heading_std", args.initial_heading_std),
        ("max_episode_steps", args.episode_steps),
    ):
        if value is not None:
            env_options[key] = value
    shaping = RewardShaping(
        sigma_y=args.sigma_y, sigma_psi=args.sigma_psi, w_action=args.w_action,
        w_wide=args.w_wide, sigma_y_wide=args.sigma_y_wide, alive=args.alive,
    )  # fmt: skip
    cfg = TrainConfig(
        algo=args.algo,
        n_envs=args.n_envs,
        total_timesteps=args.timesteps,
        seed=args.seed,
        out_dir=args.out or f"runs/lane_keep_{args.algo}",
        env_options=env_options,
        groups=tuple(args.group or ()),
        randomization=dict(args.randomize) if args.randomize else None,
        warm_start_steps=args.warm_start_steps,
        teacher_policy=args.teacher_policy,
        shaping=shaping,
        hyperparameters=dict(args.hp or []),
        net_arch=args.net_arch,
        log_std_init=args.log_std_init,
        checkpoint_every=args.checkpoint_every,
        eval_every=args.eval_every,
        resume=args.resume,
        threads=args.threads,
        progress=not args.no_progress,
        tensorboard=not args.no_tensorboard,
    )
    res = train(cfg, log=lambda line: print(line, flush=True))
    done = timesteps_text(
        args.algo, res.timesteps, res.requested_timesteps, res.rollout_timesteps,
        res.start_timesteps,
    )  # fmt: skip
    print(
        f"{done} in {_elapsed(args):.1f} s (learning {res.wall_s:.1f} s, "
        f"{res.steps_per_s:.0f} env-steps/s); policy {res.model_path}"
    )
    if res.eval_history:
        e = res.eval_history[-1]
        print(f"held-out evaluation: SDLP {e['sdlp_mm']:.3f} mm, {e['completed']:.0%} completed")
    print(
        f"checkpoints in {res.out_dir}/checkpoints, TensorBoard: tensorboard --logdir "
        f"{res.out_dir}/tb"
    )
    return 0


def _add_train_parser(sub: argparse._SubParsersAction) -> None:
    from aerohandling.drivers.training import DEFAULT_ENV_OPTIONS, RewardShaping, TrainConfig

    d, s = TrainConfig(), RewardShaping()
    tr = sub.add_parser(
        "train",
        help="train a learned lane-keeping driver (PPO or SAC) on the batched env",
        description="Train a stable-baselines3 policy on N cars of the batched lane-keeping "
        "env, with a progress bar, TensorBoard logs (<out>/tb), checkpoints "
        "(<out>/checkpoints) and resume. The result, <out>/final.zip, drives through "
        "aerohandling.drivers.learned.LearnedDriver. Setup and figures: docs/learned_driver.md.",
    )
    tr.add_argument("--algo", choices=("ppo", "sac"), default="ppo", help="(default ppo)")
    tr.add_argument(
        "--n-envs", type=_count, default=d.n_envs, help=f"cars in the batch (default {d.n_envs})"
    )
    tr.add_argument(
        "--timesteps",
        type=_count,
        default=d.total_timesteps,
        help="total env-steps, a resumed run's included, rounded up to whole rollouts "
        f"(n_steps x n-envs for PPO; default {d.total_timesteps:.0e})",
    )
    tr.add_argument("--seed", type=int, default=d.seed, help=f"(default {d.seed})")
    tr.add_argument("--out", default=None, help="output folder (default runs/lane_keep_ALGO)")
    tr.add_argument(
        "--resume",
        default=None,
        metavar="PATH",
        help="continue from a checkpoint .zip, keeping its timestep counter",
    )
    env = tr.add_argument_group(
        "environment (defaults: "
        + ", ".join(f"{k}={v}" for k, v in DEFAULT_ENV_OPTIONS.items())
        + ")"
    )
    env.add_argument(
        "--configuration",
        default=None,
        help="aero configuration, e.g. baseline, combi_lamp_vg, or a configuration file "
        "my_vg.yaml (docs/extending.md)",
    )
    env.add_argument("--tyre-model", choices=("magic_formula", "linear"), default=None)
    env.add_argument(
        "--initial-offset-std",
        type=float,
        default=None,
        metavar="M",
        help="random initial lateral offset (m), for exploration",
    )
    env.add_argument("--initial-heading-std", type=float, default=None, metavar="RAD")
    env.add_argument(
        "--episode-steps", type=_count, default=None, help="episode length in steps of 0.01 s"
    )
    env.add_argument(
        "--env-option",
        type=key_value,
        action="append",
        metavar="KEY=VALUE",
        help="any other LaneKeep option (JSON value), repeatable",
    )
    env.add_argument(
        "--group",
        type=_group,
        action="append",
        metavar="CARS:KEY=VALUE,...",
        help="CARS of the N drive with these options instead (e.g. 8:configuration="
        "combi_lamp_vg), repeatable",
    )
    env.add_argument(
        "--randomize",
        type=key_value,
        action="append",
        metavar="KEY=VALUE",
        help="scenario and disturbance randomisation over groups of cars (JSON values, "
        "repeatable): groups, every (env-steps between draws), scenarios ({name: weight}), "
        "configurations, turbulence_intensity ([lo, hi]), road_classes, speed_kmh ([lo, hi]); "
        "docs/learned_driver.md",
    )
    rl = tr.add_argument_group("learning")
    rl.add_argument(
        "--hp",
        type=key_value,
        action="append",
        metavar="KEY=VALUE",
        help="algorithm hyperparameter, e.g. n_steps=256 (repeatable; defaults in "
        "docs/learned_driver.md)",
    )
    rl.add_argument(
        "--net-arch", type=_layers, default=d.net_arch, help="hidden layer widths (default 64,64)"
    )
    rl.add_argument(
        "--log-std-init",
        type=float,
        default=d.log_std_init,
        help=f"initial log std of the action noise (default {d.log_std_init})",
    )
    rl.add_argument(
        "--sigma-y",
        type=positive,
        default=s.sigma_y,
        help=f"reward: lateral scale, m (default {s.sigma_y})",
    )
    rl.add_argument(
        "--sigma-psi",
        type=positive,
        default=s.sigma_psi,
        help=f"reward: heading scale, rad (default {s.sigma_psi})",
    )
    rl.add_argument(
        "--w-action",
        type=float,
        default=s.w_action,
        help=f"reward: action penalty weight (default {s.w_action})",
    )
    rl.add_argument(
        "--w-wide",
        type=float,
        default=s.w_wide,
        help="reward: weight of the wide lateral term w_wide exp(-|y|/sigma_y_wide), which "
        f"makes events (gust, lane change) worth steering through (default {s.w_wide}: off)",
    )
    rl.add_argument(
        "--sigma-y-wide",
        type=positive,
        default=s.sigma_y_wide,
        help=f"reward: lateral scale of the wide term, m (default {s.sigma_y_wide})",
    )
    rl.add_argument(
        "--alive",
        type=float,
        default=s.alive,
        help="reward: bonus per step in the lane; >= --w-action makes every such step worth "
        f">= 0, so that leaving the lane never pays (default {s.alive})",
    )
    rl.add_argument(
        "--warm-start-steps",
        type=int,
        default=d.warm_start_steps,
        metavar="N",
        help="before RL, fit the policy to an observation-only preview steering law on N "
        "env-steps of the training env (imitation warm start; default 0: none)",
    )
    rl.add_argument(
        "--teacher-policy",
        default=None,
        metavar="P.zip",
        help="with --warm-start-steps: near the lane centre the teacher follows this policy "
        "(e.g. drivers/policies/lane_keep_ppo_v1.zip), far off the preview law",
    )
    run = tr.add_argument_group("run")
    run.add_argument(
        "--checkpoint-every",
        type=_count,
        default=d.checkpoint_every,
        help=f"env-steps between checkpoints (default {d.checkpoint_every})",
    )
    run.add_argument(
        "--eval-every",
        type=int,
        default=d.eval_every,
        help=f"env-steps between held-out evaluations, 0 for none (default {d.eval_every})",
    )
    run.add_argument(
        "--threads",
        type=_count,
        default=None,
        help="torch threads, capped at the core count (default 1)",
    )
    _add_no_progress(run)
    run.add_argument("--no-tensorboard", action="store_true", help="no TensorBoard logs")
    ex = tr.add_argument_group("export instead of training")
    ex.add_argument(
        "--export-onnx",
        default=None,
        metavar="OUT.onnx",
        help="write a policy as ONNX (observation -> clipped deterministic action, "
        "docs/learned_driver.md) and train nothing",
    )
    ex.add_argument(
        "--policy",
        default=None,
        metavar="P.zip",
        help="with --export-onnx: the policy (default the shipped lane_keep_ppo.zip)",
    )
    tr.set_defaults(func=_cmd_train)


def _add_ratings_arguments(ev: argparse.ArgumentParser) -> None:
    from aerohandling.evaluation.hil.cli import add_ratings_arguments

    add_ratings_arguments(ev)


def _add_drive_parser(sub: argparse._SubParsersAction) -> None:
    from aerohandling.evaluation.hil.cli import add_drive_parser

    add_drive_parser(sub)


def build_parser() -> argparse.ArgumentParser:
    from aerohandling.evaluation.traces import SERIES  # light: no numpy at import

    parser = argparse.ArgumentParser(
        prog="aerohandling",
        description="Driver-in-the-loop handling evaluation with unsteady aerodynamic loads.",
    )
    parser.add_argument("--version", action="version", version=f"aerohandling {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    demo = sub.add_parser(
        "demo",
        help="plant demo: a small steering step at 120 km/h and the handling figures",
        description="Simulate the vehicle plant for a few seconds at highway speed with a small "
        "steering-wheel step and print closed-form and simulated handling figures.",
    )
    demo.add_argument(
        "--vehicle",
        default="hatchback_c_segment",
        help="shipped vehicle name or a YAML parameter file",
    )
    demo.add_argument(
        "--speed-kmh",
        type=positive,
        default=None,
        help="speed in km/h (default: the vehicle file's, 120)",
    )
    demo.add_argument("--duration", type=positive, default=10.0, help="seconds (default 10)")
    demo.add_argument(
        "--step-deg", type=float, default=2.0, help="steering-wheel step in degrees (default 2)"
    )
    demo.set_defaults(func=_cmd_demo)

    ev = sub.add_parser(
        "evaluate",
        help="run an evaluation campaign (default: baseline vs combi_lamp_vg) and report",
        description="Run (or resume) a campaign of configurations x drivers x seeds x scenarios "
        "and write summary.json, report.html, the SQLite store, CSV/Parquet exports and each "
        "run's time series (traces/). With no arguments: the default campaign "
        "(configs/campaigns/default.yaml) into results/default. See docs/evaluation.md.",
    )
    ev.add_argument(
        "--campaign",
        default=None,
        metavar="FILE|NAME",
        help="campaign YAML file, or a shipped name: "
        + ", ".join(shipped_names("campaigns"))
        + " (configs/campaigns/; default: default)",
    )
    ev.add_argument("--out", default=None, help="output folder (default results/default)")
    ev.add_argument(
        "--backend",
        choices=("inline", "pool", "ray"),
        default="pool",
        help="where runs execute (default: a local process pool)",
    )
    ev.add_argument("--workers", type=int_at_least(1), default=None, help="parallel workers")
    ev.add_argument(
        "--ray-address", default=None, help="Ray cluster address (default: start a local Ray)"
    )
    ev.add_argument(
        "--export",
        default="csv,parquet",
        help="comma-separated exports of the metric table: csv, parquet (default both; '' for "
        "none)",
    )
    ev.add_argument(
        "--export-series",
        choices=SERIES,
        default="all",
        help="which runs write their time series to OUT/traces/ (one .npz per run, ~0.2 MB "
        "for 60 s): all (default), the first seed's only (what the report plots), none",
    )
    ev.add_argument(
        "--wait",
        action="store_true",
        help="if another aerohandling process is writing --out, wait for it to finish instead "
        "of stopping with an error (then resume: its finished runs are not redone)",
    )
    _add_no_progress(ev)
    _add_ratings_arguments(ev)
    ev.set_defaults(func=_cmd_evaluate)

    _add_train_parser(sub)
    _add_identify(sub)
    _add_drive_parser(sub)
    _add_paper_parser(sub)
    return parser


def _cmd_paper(args: argparse.Namespace) -> int:
    from aerohandling.paper import run_paper

    claims = run_paper(args.out, reduced=args.reduced, campaign_results=args.campaign_results,
                       backend=args.backend, progress=not args.no_progress)  # fmt: skip
    width = max(len(c.id) for c in claims)
    for c in claims:
        print(f"  {'pass' if c.passed else 'FAIL'}  {c.id:<{width}}  {c.measured}")
    n = sum(c.passed for c in claims)
    print(
        f"{n} of {len(claims)} claims pass; wrote {args.out}/paper.html, claims.json, PNGs "
        f"({_elapsed(args):.1f} s)"
    )
    return 0


def _add_paper_parser(sub: argparse._SubParsersAction) -> None:
    pp = sub.add_parser(
        "paper",
        help="regenerate the seed paper's figures and check its claims",
        description="Regenerate, from the framework's models, drivers and generated data, the "
        "analogues of the seed's Figs. 4-11 and its track-test claim; write PNG figures, "
        "claims.json (statement, expected, measured, pass/fail) and a self-contained paper.html.",
    )
    pp.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    pp.add_argument(
        "--reduced",
        action="store_true",
        help="a short track-test campaign (MPC, 4 seeds x 30 s) instead of the default",
    )
    pp.add_argument(
        "--campaign-results",
        default=None,
        metavar="DIR",
        help="reuse the summary.json of an `aerohandling evaluate` output folder",
    )
    pp.add_argument(
        "--backend",
        choices=("inline", "pool", "ray"),
        default="pool",
        help="backend of the track-test campaign (default pool)",
    )
    _add_no_progress(pp)
    pp.set_defaults(func=_cmd_paper)


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; the exit code: 0 done, 2 bad input or an environment fault (one line
    on stderr naming the file, field or value), 130 interrupted, 70 an internal error (a bug:
    a crash log holds the traceback; ``AEROHANDLING_DEBUG=1`` re-raises it instead)."""
    from .errors import run_guarded, startup_failed

    started = time.perf_counter()
    given = list(sys.argv[1:] if argv is None else argv)  # for a crash log
    try:
        parser = build_parser()
        args = parser.parse_args(given)
    except (Exception, KeyboardInterrupt) as err:  # SystemExit (usage, --help) goes through
        return startup_failed(err, given)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    args.started = started
    args.argv = given
    return run_guarded(args)


if __name__ == "__main__":
    sys.exit(main())
