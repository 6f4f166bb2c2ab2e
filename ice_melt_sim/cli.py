"""Command line: ``ice-melt-sim run SCENE ...`` (headless) and ``ice-melt-sim scenes``."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from .viz import COLOR_MODES  # (viz/__init__ imports nothing: no Warp to parse arguments)


def _cmd_scenes(args) -> int:
    import yaml

    from .scene.loader import builtin_scenes

    scenes = builtin_scenes()
    if not scenes:
        print("no built-in scenes found", file=sys.stderr)
        return 1
    width = max(len(n) for n in scenes)
    for name, path in scenes.items():
        try:
            desc = (yaml.safe_load(path.read_text()) or {}).get("description", "")
        except Exception:  # a broken file is still listed; `run` will report the error
            desc = "(unreadable)"
        first = str(desc).strip().splitlines()[0] if str(desc).strip() else ""
        print(f"{name:<{width}}  {first}")
    return 0


def _cmd_run(args) -> int:
    from .scene.loader import SceneError
    from .solver.warp_init import init_warp

    init_warp()
    from .runtime import CallbackSink, CsvSink, NpzSink, Runner
    from .solver import Simulation

    overrides = list(args.set)
    if args.fast:
        from .scene.fast import fast_overrides

        overrides = fast_overrides() + overrides
    if args.paper_scale:
        from .scene.paper_scale import paper_overrides

        try:
            overrides = paper_overrides(Path(args.scene).stem) + overrides
        except ValueError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
    try:
        sim = Simulation(args.scene, overrides=overrides, device=args.device, graph=not args.no_graph)
    except (SceneError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    before_step = []
    if args.drive:
        from .demos.gripper_driver import drive_headless

        try:
            before_step.append({"gripper": drive_headless}[args.drive](sim))
        except ValueError as e:
            print(f"error: --drive {args.drive}: {e}", file=sys.stderr)
            return 2
    if args.surfaces and not (math.isfinite(args.surfaces_rate) and args.surfaces_rate > 0):
        print("error: --surfaces-rate must be a positive rate [Hz]", file=sys.stderr)
        return 2
    duration = args.duration if args.duration is not None else sim.scene.duration_s
    if not (math.isfinite(duration) and duration > 0):
        print("error: --duration must be a positive number of seconds", file=sys.stderr)
        return 2
    out = Path(args.out or f"out/{sim.scene.name}")
    try:
        out.mkdir(parents=True, exist_ok=True)
        sinks = [CsvSink(out / "stats.csv"), NpzSink(out)]
    except OSError as e:
        print(f"error: cannot write to {out}: {e}", file=sys.stderr)
        return 2
    if args.bag:
        try:
            from .ros.recorder import BagRecorder, BagSink, RecorderError
        except ImportError as e:
            print(f"error: --bag needs the ROS 2 Python packages (rclpy, rosbags): {e}", file=sys.stderr)
            return 2
        try:
            sinks.append(BagSink(BagRecorder(args.bag, log=lambda t: print(f"error: {t}", file=sys.stderr)),
                                 scene=sim.scene, surfaces_rate_hz=args.surfaces_rate if args.surfaces else 0.0))
        except RecorderError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
    if args.rerun:
        from .viz.rerun_log import RerunLogger

        sinks.append(RerunLogger(save=args.rerun, rate_hz=args.rerun_rate, voxel_size_m=sim.scene.voxel_size_m,
                                 surfaces=args.surfaces, color_by=args.color_by))
    elif args.surfaces and not args.bag:
        print("error: --surfaces adds the iso-surfaces to the --rerun recording (or the --bag): give one",
              file=sys.stderr)
        return 2

    # SIGTERM ends a run like Ctrl-C: what was computed is written and the bag is closed
    import signal

    def _term(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, _term)
    steps = max(1, int(round(duration / sim.scene.time_step_s)))
    print(f"{sim.scene.name}: {sim.state.n} particles on {sim.device}, {steps} steps of "
          f"{sim.scene.time_step_s:g} s ({sim.substeps} substeps each) -> {out}", file=sys.stderr)
    bar = None
    if not args.no_progress:
        from tqdm import tqdm

        bar = tqdm(total=steps, unit="step", file=sys.stderr, dynamic_ncols=True)

        def progress(f):
            if f.step > 0:
                bar.update(1)
                s = f.stats
                bar.set_postfix(t=f"{s.time_s:.2f}s", ice=s.n_ice, water=s.n_water, bodies=s.n_bodies, refresh=False)
        sinks.append(CallbackSink(progress))
    warnings: list[str] = []
    runner = Runner(sim, sinks, before_step=before_step, warn=warnings.append)
    try:
        runner.run(steps=steps)
    except KeyboardInterrupt:
        print("\ninterrupted: writing what was computed", file=sys.stderr)
    finally:
        if bar is not None:
            bar.close()
        runner.close()
    for msg in warnings:
        print(f"warning: {msg}", file=sys.stderr)
    s = sim.last_stats
    print(f"done: t={s.time_s:.3f} s, ice {s.ice_mass_kg * 1e3:.2f} g, water {s.water_mass_kg * 1e3:.2f} g, "
          f"{s.n_bodies} bodies, {s.wall_ms_per_step:.1f} ms/step", file=sys.stderr)
    return 0


def _cmd_node(args, rest) -> int:
    from .ros.node import main as node_main

    ros = list(rest)
    if "--ros-args" not in ros:
        ros.insert(0, "--ros-args")
    i = ros.index("--ros-args") + 1
    extra = ["-p", f"scene:={args.scene}"]
    if args.device:
        extra += ["-p", f"device:={args.device}"]
    return node_main(["ice_melt_node"] + ros[:i] + extra + ros[i:])


def _cmd_replay(args) -> int:
    from .ros.replay import melt_curve, to_rerun

    if not Path(args.bag).is_dir():
        print(f"error: {args.bag} is not a bag folder", file=sys.stderr)
        return 2
    if not args.rerun and not args.stats:
        print("error: give --rerun OUT.rrd and/or --stats", file=sys.stderr)
        return 2
    if args.rerun:
        out = Path(args.rerun)
        if out.is_dir():
            print(f"error: --rerun {out} is a folder; give a file name (OUT.rrd)", file=sys.stderr)
            return 2
        if out.exists() and not args.force:
            print(f"error: --rerun {out} exists; give another name or --force to overwrite it", file=sys.stderr)
            return 2
    if args.surfaces:
        from .solver.warp_init import init_warp

        init_warp()
    rc = 0
    try:
        if args.rerun:
            rc |= to_rerun(args.bag, args.rerun, color_by=args.color_by, surfaces=args.surfaces)
        if args.stats:
            rc |= melt_curve(args.bag)
    except BrokenPipeError:  # `replay --stats | head`: the reader has what it wanted
        _quiet_broken_pipe()
        return 0
    except Exception as e:  # noqa: BLE001 - rosbags and the deserialiser raise many types on a bad bag
        print(f"error: {args.bag}: cannot read it as a bag ({type(e).__name__}: {str(e)[:200]}); if a hard stop "
              f"cut it short, `ice-melt-sim bag-repair {args.bag}` rebuilds it", file=sys.stderr)
        return 2
    return rc


def _quiet_broken_pipe() -> None:
    """After a BrokenPipeError on stdout: point stdout at /dev/null so the interpreter's final
    flush does not raise again."""
    import os

    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())


def _cmd_bag_repair(args) -> int:
    from .ros.recorder import RecorderError, repair_bag

    try:
        r = repair_bag(args.bag)
    except RecorderError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"{args.bag}: {r['messages']} messages on {r['topics']} topics, up to t = {r['end_time_s']:.3f} s"
          + (f" (the file was cut: {r['cut']})" if r["cut"] else " (the file was complete)"), file=sys.stderr)
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="ice-melt-sim", description=__doc__)
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run a scene headless, writing stats.csv and final_state.npz")
    r.add_argument("scene", help="scene YAML file or built-in scene name (see `ice-melt-sim scenes`)")
    r.add_argument("--duration", type=float, default=None, help="seconds of simulated time (default: scene)")
    r.add_argument("--device", default=None, help="cpu or cuda:0 (default: Warp's preferred device)")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene field by dotted path, e.g. objects.0.temperature_k=260")
    r.add_argument("--paper-scale", action="store_true",
                   help="the paper's particle counts for its six scenes (Figs. 5-10; scene/paper_scale.py), "
                        "before any --set")
    r.add_argument("--fast", action="store_true",
                   help="the option set with which the paper's scenes run fastest on a GPU (dfsph, adaptive CFL, "
                        "contact springs per body, RKL1 heat; scene/fast.py), after --paper-scale, before any --set")
    r.add_argument("--out", default=None, help="output folder (default: out/<scene name>)")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument("--no-graph", action="store_true",
                   help="launch the substeps kernel by kernel instead of replaying them as a captured graph")
    r.add_argument("--rerun", default=None, metavar="OUT.rrd", help="also log to a rerun recording")
    r.add_argument("--rerun-rate", type=float, default=20.0, help="rerun frames per second of simulated time")
    r.add_argument("--surfaces", action="store_true",
                   help="add the ice and water iso-surfaces to the --rerun recording (every frame) and the --bag "
                        "(/surfaces, at --surfaces-rate)")
    r.add_argument("--surfaces-rate", type=float, default=2.0, help="--bag surfaces per second of simulated time")
    r.add_argument("--color-by", default="phase_temperature", choices=COLOR_MODES,
                   help="particle colours in rerun (README: colours)")
    r.add_argument("--bag", default=None, metavar="DIR",
                   help="also record the node's topics to this new rosbag2 (MCAP) folder")
    r.add_argument("--drive", default=None, choices=["gripper"],
                   help="move the scene's colliders by a built-in plan (gripper: close the first two "
                        "colliders on what is between them, lift, hold), as the ROS demo driver does")
    r.set_defaults(func=_cmd_run)
    s = sub.add_parser("scenes", help="list the built-in scenes")
    s.set_defaults(func=_cmd_scenes)
    rp = sub.add_parser("replay", help="turn a recorded bag into a rerun recording, or print its melt curve")
    rp.add_argument("bag", help="a bag folder recorded by the node or by run --bag")
    rp.add_argument("--rerun", default=None, metavar="OUT.rrd", help="write a rerun recording")
    rp.add_argument("--stats", action="store_true", help="print the melt curve (CSV) from melt_stats")
    rp.add_argument("--color-by", default="phase_temperature", choices=COLOR_MODES)
    rp.add_argument("--surfaces", action="store_true",
                    help="rebuild the ice and water iso-surfaces from each recorded cloud into the recording")
    rp.add_argument("--force", action="store_true", help="overwrite an existing --rerun file")
    rp.set_defaults(func=_cmd_replay)
    br = sub.add_parser("bag-repair", help="rebuild a bag cut short by a hard stop or a full disk")
    br.add_argument("bag", help="the bag folder (its MCAP file is kept as .mcap.damaged)")
    br.set_defaults(func=_cmd_bag_repair)
    nd = sub.add_parser("node", help="run the ROS 2 node on a scene (then --ros-args ... as for ice_melt_node)")
    nd.add_argument("scene", help="scene YAML file or built-in scene name")
    nd.add_argument("--device", default=None, help="cpu or cuda:0")
    nd.set_defaults(func=_cmd_node)
    return ap


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    rest = []
    if "--ros-args" in argv:
        k = argv.index("--ros-args")
        argv, rest = argv[:k], argv[k:]
    args = build_parser().parse_args(argv)
    if args.cmd == "node":
        return _cmd_node(args, rest)
    if rest:
        print("error: --ros-args is for `ice-melt-sim node`", file=sys.stderr)
        return 2
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
