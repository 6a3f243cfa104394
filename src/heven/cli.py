"""The `heven` command: parses arguments, calls one library function, prints the result.

Bad input (a malformed file, an unknown name, a bad number) exits with code 2 and one line
naming what is wrong; `--json` prints machine-readable output on stdout.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from heven import __version__
from heven.core import HevenError

Handler = Callable[[argparse.Namespace], object]


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr and exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def _non_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text} must be >= 0")
    return value


def _positive_int(text: str) -> int:
    value = _non_negative_int(text)
    if value == 0:
        raise argparse.ArgumentTypeError("must be >= 1")
    return value


def _strict_json(value: object) -> object:
    """`value` with every non-finite float (an unreachable goal's inf D2G) as null, so that the
    output is standard JSON."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {key: _strict_json(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [_strict_json(item) for item in value]
    return value


def _emit(args: argparse.Namespace, payload: object, text: str) -> None:
    print(json.dumps(_strict_json(payload), indent=1, allow_nan=False) if args.json else text)


# --- scenes -------------------------------------------------------------------------------


def _scenes_generate(args: argparse.Namespace) -> int:
    from heven.bench.progress import progress
    from heven.world.generation import generate_scenes
    from heven.world.scene import save_scene

    out = Path(args.out)
    written = []
    scenes = generate_scenes(args.suite, args.count, args.seed)
    for scene in progress(scenes, total=args.count, description=f"generating {args.suite}"):
        path = out / f"{scene.id}.json"
        save_scene(scene, path)
        written.append(str(path))
    _emit(args, {"scenes": written}, f"wrote {len(written)} scenes to {out}")
    return 0


def _scenes_import(args: argparse.Namespace) -> int:
    from heven.world.importers.procthor import import_ai2thor_metadata, import_procthor
    from heven.world.scene import save_scene

    out = Path(args.out)
    source = import_ai2thor_metadata(limit=args.limit) if args.ai2thor else None
    if source is None:
        if args.file is None:
            raise HevenError("give a house FILE, or --ai2thor for the scenes procthor ships")
        source = import_procthor(args.file, limit=args.limit)
    written, reports = [], []
    for scene, report in source:
        path = out / f"{scene.id}.json"
        save_scene(scene, path)
        written.append(str(path))
        reports.append(report.to_dict())
    skipped = sum(len(r.get("skipped", [])) for r in reports)
    _emit(
        args,
        {"scenes": written, "reports": reports},
        f"wrote {len(written)} scenes to {out} ({skipped} assets skipped; see --json)",
    )
    return 0


def _scenes_show(args: argparse.Namespace) -> int:
    import numpy as np

    from heven.world.render import render_scene
    from heven.world.scene import load_scene

    scene = load_scene(args.scene)
    trajectory = np.loadtxt(args.trajectory, delimiter=",", ndmin=2) if args.trajectory else None
    render_scene(scene, args.out, trajectory=trajectory, title=scene.id, highlight=args.highlight)
    _emit(args, {"png": str(args.out)}, f"wrote {args.out}")
    return 0


def _scenes_validate(args: argparse.Namespace) -> int:
    from heven.world.scene import load_scene
    from heven.world.validate import validate_scene

    results = {str(path): validate_scene(load_scene(path)) for path in args.scenes}
    shown = [(path, p) for path, problems in results.items() for p in problems]
    lines = [
        f"{path}: {p.severity}: {p.check}: {p.element}: {p.message}"
        for path, p in shown
        if p.severity != "info"
    ]
    bad = [path for path, problems in results.items() if any(p.is_error for p in problems)]
    warnings = sum(p.severity == "warning" for _, p in shown)
    lines.append(f"{len(results) - len(bad)} of {len(results)} scenes valid ({warnings} warnings)")
    payload = {
        "scenes": {path: [p.to_dict() for p in problems] for path, problems in results.items()},
        "valid": len(results) - len(bad),
    }
    _emit(args, payload, "\n".join(lines))
    return 1 if bad else 0


# --- episodes ------------------------------------------------------------------------------


def _episodes_generate(args: argparse.Namespace) -> int:
    from heven.bench.episodes import generate_episodes, save_episodes
    from heven.bench.scenes import load_scene_dir

    scenes = load_scene_dir(args.scenes)
    episodes = generate_episodes(scenes, args.per_scene, args.seed)
    save_episodes(episodes, args.out)
    _emit(
        args,
        {"episodes": len(episodes), "skipped": len(episodes.skipped), "out": str(args.out)},
        f"wrote {len(episodes)} episodes from {len(scenes)} scenes to {args.out} "
        f"({len(episodes.skipped)} targets skipped: no reachable floor within the success radius)",
    )
    return 0


# --- explore and evaluate -----------------------------------------------------------------


def _explore(args: argparse.Namespace) -> int:
    from heven.bench.explore_commands import explore_command

    r = explore_command(args.scene, args.out, args.seed)
    text = (
        f"explored {r['scene']}: coverage {r['coverage']:.3f} of the free space, "
        f"{r['steps']:.0f} steps, {r['objects']} objects, {r['rooms']} rooms, "
        f"{r['seconds']:.1f} s ({r['stop_reason']}); wrote {r['out']}"
    )
    _emit(args, r, text)
    return 0


def _eval_perception(args: argparse.Namespace) -> int:
    from heven.bench.explore_commands import eval_perception_command

    r = eval_perception_command(args.explore_dir, args.scene)
    furniture, objects = r["furniture"], r["objects"]
    lines = [
        f"furniture: recall {furniture['recall']:.3f}, precision {furniture['precision']:.3f}",
        f"objects:   recall {objects['recall']:.3f}, precision {objects['precision']:.3f}",
    ]
    if "rooms" in r:
        lines.append(f"rooms:     purity {r['rooms']['purity']:.3f}")
    if "free_space" in r:
        lines.append(f"coverage:  {r['free_space']['coverage']:.3f}")
    _emit(args, r, "\n".join(lines))
    return 0


# --- sst ---------------------------------------------------------------------------------


def _stats_line(stats: dict) -> str:
    return (
        f"depth {stats['depth']}: {stats['rooms']} rooms, {stats['areas']} areas, "
        f"{stats['pillars']} pillars, {stats['members']} members, {stats['size_mb']:.3f} MB"
    )


def _sst_build(args: argparse.Namespace) -> int:
    from heven.bench.sst_commands import build_command

    r = build_command(
        args.out, args.explore_dir, args.scene, args.seed, args.depth, args.vlm, args.png
    )
    _emit(args, r, f"wrote {args.out}: {_stats_line(r)}")
    return 0


def _sst_show(args: argparse.Namespace) -> int:
    from heven.bench.sst_commands import show_command

    r = show_command(args.sst, args.explore, args.png)
    _emit(args, r, r["text"])
    return 0


def _sst_stats(args: argparse.Namespace) -> int:
    from heven.bench.sst_commands import stats_command

    r = stats_command(args.sst)
    _emit(args, r, _stats_line(r))
    return 0


# --- search and bench --------------------------------------------------------------------


def _search(args: argparse.Namespace) -> int:
    from heven.bench.search import format_search, search_scene
    from heven.vlm.config import load_vlm_config

    record = search_scene(
        args.scene,
        args.query,
        args.out,
        sst=args.sst,
        method=args.method,
        vlm=args.vlm,
        vlm_config=load_vlm_config(args.vlm_config),
        seed=args.seed,
    )
    _emit(args, record, format_search(record))
    return 0


def _bench(args: argparse.Namespace) -> int:
    from heven.bench.report import report_markdown
    from heven.bench.run import run_bench
    from heven.vlm.config import load_vlm_config

    summary = run_bench(
        args.scenes,
        args.out,
        args.methods,
        episodes=args.episodes,
        per_scene=args.per_scene,
        seed=args.seed,
        vlm=args.vlm,
        vlm_config=load_vlm_config(args.vlm_config),
        limit=args.limit,
        workers=args.workers,
    )
    _emit(args, summary, report_markdown(summary))
    return 0


# --- vlm ---------------------------------------------------------------------------------


def _vlm_text(result: dict, lines: list[str]) -> str:
    usage = result["usage"]
    lines.append(
        f"({usage['input_tokens']} input + {usage['output_tokens']} output tokens, "
        f"{result['latency_s']:.2f} s)"
    )
    if "error" in result:
        lines.append(f"the model failed, this is the fallback: {result['error']}")
    return "\n".join(lines)


def _vlm_score(args: argparse.Namespace) -> int:
    from heven.vlm.commands import score_command

    result = score_command(args.query, args.candidates, args.backend, args.config)
    ranked = sorted(result["scores"].items(), key=lambda item: -item[1])
    _emit(args, result, _vlm_text(result, [f"{p:.3f}  {cid}" for cid, p in ranked]))
    return 0


def _vlm_verify(args: argparse.Namespace) -> int:
    from heven.vlm.commands import verify_command

    result = verify_command(
        args.query, args.label, args.attribute, args.crop, args.backend, args.config
    )
    verdict = "the target" if result["is_target"] else "not the target"
    line = f"{verdict} (confidence {result['confidence']:.2f})"
    _emit(args, result, _vlm_text(result, [line]))
    return 0


def _vlm_caption(args: argparse.Namespace) -> int:
    from heven.vlm.commands import caption_command

    result = caption_command(args.children, args.backend, args.config)
    _emit(args, result, _vlm_text(result, [result["caption"]]))
    return 0


# --- demo ----------------------------------------------------------------------------------


def _demo(args: argparse.Namespace) -> int:
    from heven.bench.demo import format_demo, run_demo

    result = run_demo(Path(args.out), seed=args.seed)
    _emit(args, result, format_demo(result))
    return 0


# --- parser --------------------------------------------------------------------------------


def _add(sub, name: str, handler: Handler, help_text: str) -> argparse.ArgumentParser:
    parser = sub.add_parser(name, help=help_text, description=help_text)
    parser.set_defaults(handler=handler)
    parser.add_argument("--json", action="store_true", help="print machine-readable JSON")
    return parser


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="heven", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"heven {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress details")
    commands = parser.add_subparsers(
        dest="command", required=True, metavar="COMMAND", parser_class=_Parser
    )

    scenes = commands.add_parser("scenes", help="generate, import, show and validate homes")
    scene_cmds = scenes.add_subparsers(dest="scenes_command", required=True, metavar="ACTION")
    gen = _add(scene_cmds, "generate", _scenes_generate, "generate procedural homes")
    gen.add_argument("--suite", required=True, choices=["multi-room", "single-room"])
    gen.add_argument("--count", type=_positive_int, default=1)
    gen.add_argument("--seed", type=_non_negative_int, default=0)
    gen.add_argument("--out", required=True, type=Path, help="output folder")

    imp = _add(scene_cmds, "import-procthor", _scenes_import, "import ProcTHOR-format houses")
    imp.add_argument("file", nargs="?", help="house .json, list .json, or .jsonl[.gz]")
    imp.add_argument("--ai2thor", action="store_true", help="the iTHOR scenes procthor ships")
    imp.add_argument("--out", required=True, type=Path)
    imp.add_argument("--limit", type=_positive_int, default=None)

    show = _add(scene_cmds, "show", _scenes_show, "draw a home from above as a PNG")
    show.add_argument("scene", type=Path)
    show.add_argument("--out", required=True, type=Path)
    show.add_argument("--trajectory", type=Path, help="CSV of x,y[,yaw] rows to draw")
    show.add_argument("--highlight", help="id of a small object to ring (e.g. a target)")

    val = _add(scene_cmds, "validate", _scenes_validate, "check scene files")
    val.add_argument("scenes", nargs="+", type=Path)

    episodes = commands.add_parser("episodes", help="search episodes over a folder of homes")
    ep_cmds = episodes.add_subparsers(dest="episodes_command", required=True, metavar="ACTION")
    epgen = _add(ep_cmds, "generate", _episodes_generate, "generate search episodes")
    epgen.add_argument("--scenes", required=True, type=Path)
    epgen.add_argument("--per-scene", type=_positive_int, default=10)
    epgen.add_argument("--seed", type=_non_negative_int, default=0)
    epgen.add_argument("--out", required=True, type=Path)

    explore = _add(commands, "explore", _explore, "explore a home and map it (memory building)")
    explore.add_argument("scene", type=Path)
    explore.add_argument("--out", required=True, type=Path, help="exploration folder to write")
    explore.add_argument("--seed", type=_non_negative_int, default=0)

    evaluate = commands.add_parser("eval", help="compare the agent's maps with ground truth")
    eval_cmds = evaluate.add_subparsers(dest="eval_command", required=True, metavar="WHAT")
    perception = _add(eval_cmds, "perception", _eval_perception, "object map, rooms, coverage")
    perception.add_argument("explore_dir", type=Path, help="folder written by heven explore")
    perception.add_argument("--scene", required=True, type=Path, help="the scene it explored")

    sst = commands.add_parser("sst", help="build, show and measure the spatial semantic tree")
    sst_cmds = sst.add_subparsers(dest="sst_command", required=True, metavar="ACTION")
    build = _add(sst_cmds, "build", _sst_build, "build an SST from an exploration (or a scene)")
    build.add_argument("explore_dir", nargs="?", type=Path, help="folder of heven explore")
    build.add_argument("--scene", type=Path, help="explore this scene first instead")
    build.add_argument("--seed", type=_non_negative_int, default=0)
    build.add_argument("--depth", type=int, choices=[0, 1, 2, 3], default=3)
    build.add_argument("--vlm", default="offline", help="VLM backend for the captions")
    build.add_argument("--out", required=True, type=Path)
    build.add_argument("--png", type=Path, help="also draw the tree over the agent's map")
    show = _add(sst_cmds, "show", _sst_show, "print an SST as text (and draw it)")
    show.add_argument("sst", type=Path)
    show.add_argument("--explore", type=Path, help="its exploration folder, for --png")
    show.add_argument("--png", type=Path)
    stats = _add(sst_cmds, "stats", _sst_stats, "counts and size of an SST")
    stats.add_argument("sst", type=Path)

    search = _add(commands, "search", _search, "find an object in a home: memory, then search")
    search.add_argument("scene", type=Path)
    search.add_argument("--query", required=True, help='e.g. "find my red leather wallet"')
    search.add_argument("--sst", type=Path, help="an SST built by heven bench or heven sst build")
    search.add_argument("--method", default="heven", help="heven, heven-blocking, heven-L0, ...")
    search.add_argument("--out", type=Path, default=Path("search-out"))
    search.add_argument("--seed", type=_non_negative_int, default=0)

    bench = _add(commands, "bench", _bench, "run methods over episodes and tabulate the metrics")
    bench.add_argument("--scenes", required=True, type=Path, help="folder of scene files")
    bench.add_argument("--episodes", type=Path, help="episodes JSONL (else drawn per scene)")
    bench.add_argument("--per-scene", type=_positive_int, default=3)
    bench.add_argument("--seed", type=_non_negative_int, default=0)
    bench.add_argument("--methods", default="heven,oracle", help="comma-separated method names")
    bench.add_argument("--limit", type=_positive_int, default=None, help="at most N episodes")
    bench.add_argument("--workers", type=_positive_int, default=1, help="processes in parallel")
    bench.add_argument("--out", required=True, type=Path)
    for command in (search, bench):
        command.add_argument("--vlm", default="offline", help="offline, openai, replay or faulty")
        command.add_argument("--vlm-config", type=Path, help="VLM config TOML (docs/vlm.md)")

    vlm = commands.add_parser("vlm", help="ask the VLM directly: score, verify, caption")
    vlm_cmds = vlm.add_subparsers(dest="vlm_command", required=True, metavar="ACTION")
    score = _add(vlm_cmds, "score", _vlm_score, "probability of finding the target per candidate")
    score.add_argument("--query", required=True)
    score.add_argument("--candidates", required=True, help='JSON list of {"id", "text"}')
    verify = _add(vlm_cmds, "verify", _vlm_verify, "is an observed object the target?")
    verify.add_argument("--query", required=True)
    verify.add_argument("--label", required=True, help="the detector's label")
    verify.add_argument("--attribute", action="append", default=[], metavar="KEY=VALUE")
    verify.add_argument("--crop", help="PNG crop of the object")
    caption = _add(vlm_cmds, "caption", _vlm_caption, "summarize children in a caption")
    caption.add_argument("--children", required=True, help="JSON list of child texts")
    for action in (score, verify, caption):
        action.add_argument(
            "--vlm", "--backend", dest="backend", choices=["offline", "openai", "replay", "faulty"]
        )
        action.add_argument(
            "--vlm-config", "--config", dest="config", help="VLM config TOML (docs/vlm.md)"
        )

    demo = _add(commands, "demo", _demo, "generate two homes and drive a scripted robot")
    demo.add_argument("--out", type=Path, default=Path("demo-out"))
    demo.add_argument("--seed", type=_non_negative_int, default=0)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    try:
        return int(args.handler(args) or 0)
    except HevenError as err:
        print(f"heven: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("heven: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
