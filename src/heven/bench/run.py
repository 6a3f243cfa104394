"""`run_bench`: methods over the episodes of a folder of scenes, on a local process pool.

1. Episodes come from a file or are generated from the seed (`bench.episodes`) and are kept
   in `<out>/episodes.jsonl`.
2. Each scene's memory (exploration and SSTs) is built once into `<out>/cache/` (one scene
   per worker task).
3. Episodes run in parallel; each result row is appended to `<out>/results.jsonl` as it
   finishes. A rerun skips the (episode, method) pairs already there: an interrupted run
   resumes where it stopped.
4. At the end `results.jsonl` is rewritten in episode and method order (so that the same
   seed gives the same file whatever the workers' timing), and `summary.json` and
   `report.md` are written.

Every episode builds its own VLM client and detector from the seed, so results do not depend
on which worker ran what.
"""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

from heven.bench.episodes import Episode, generate_episodes, load_episodes, save_episodes
from heven.bench.memory import SceneMemory, scene_memory
from heven.bench.methods import Method, resolve_methods
from heven.bench.progress import progress
from heven.bench.report import report_markdown, summarize
from heven.bench.runner import failed_episode, run_episode
from heven.bench.scenes import scene_paths
from heven.core import HevenError, InputError
from heven.core.io import write_bytes_atomic, write_json_atomic
from heven.vlm import VLMConfig, make_vlm
from heven.world.scene import Scene, load_scene

log = logging.getLogger(__name__)

RESULTS = "results.jsonl"


@dataclass(frozen=True)
class BenchJob:
    """What a worker needs to run episodes: where the scenes and the cache are, the seed and
    the VLM backend."""

    scenes: dict[str, str]  # scene id -> scene file
    cache: str
    seed: int
    vlm: str
    vlm_config: VLMConfig
    depths: tuple[int, ...]  # SST depths the methods use


# One worker's loaded scene and memory (a worker process runs many episodes), keyed by what
# they are loaded from: two benches in one process do not share them.
_SCENES: dict[str, Scene] = {}
_MEMORIES: dict[tuple, SceneMemory] = {}


def _scene(job: BenchJob, scene_id: str) -> Scene:
    path = job.scenes[scene_id]
    if path not in _SCENES:
        _SCENES.clear()  # scenes come in order: keep one
        _SCENES[path] = load_scene(path)
    return _SCENES[path]


def _memory(job: BenchJob, scene_id: str) -> SceneMemory:
    key = (job.cache, scene_id, job.seed, job.depths)
    if key not in _MEMORIES:
        _MEMORIES.clear()
        vlm = make_vlm(job.vlm, job.vlm_config)
        scene = _scene(job, scene_id)
        _MEMORIES[key] = scene_memory(scene, job.cache, job.seed, vlm, job.depths)
    return _MEMORIES[key]


def build_memory(job: BenchJob, scene_id: str) -> str:
    """Build (or find) one scene's cached memory; its id."""
    _memory(job, scene_id)
    return scene_id


def run_task(job: BenchJob, episode: Episode, method: Method) -> dict:
    """Run one (episode, method) pair; its results row (an "error" row, logged, when the
    episode cannot run, so that one bad episode does not stop the bench)."""
    scene = _scene(job, episode.scene_id)
    try:
        if method.kind == "oracle":
            return run_episode(scene, episode, method, None, None, job.seed).row
        vlm = make_vlm(job.vlm, job.vlm_config)
        memory = None if method.kind == "no-memory" else _memory(job, episode.scene_id)
        return run_episode(scene, episode, method, memory, vlm, job.seed).row
    except HevenError as error:
        log.error("episode %s (%s) could not run: %s", episode.id, method.name, error)
        return failed_episode(scene, episode, method, f"could not run: {error}").row


def read_results(path: Path) -> list[dict]:
    """The rows of a results file; a torn last line (an interrupted write) is dropped."""
    if not path.exists():
        return []
    rows = []
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        if not line.strip():
            continue
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            log.warning("%s: line %d is not JSON (an interrupted write): dropped", path, number)
    return rows


def _append(path: Path, row: dict) -> None:
    with path.open("a", encoding="utf-8") as file:
        file.write(json.dumps(row, sort_keys=True) + "\n")
        file.flush()
        os.fsync(file.fileno())


def _write_rows(path: Path, rows: list[dict]) -> None:
    text = "".join(json.dumps(row, sort_keys=True) + "\n" for row in rows)
    write_bytes_atomic(path, text.encode("utf-8"))


def _episodes(
    scenes: dict[str, str], episodes_file: str | os.PathLike | None, per_scene: int, seed: int
) -> list[Episode]:
    if episodes_file is not None:
        episodes = load_episodes(episodes_file)
        unknown = sorted({e.scene_id for e in episodes} - set(scenes))
        if unknown:
            raise InputError(
                f"{episodes_file}: episodes for scenes not in the folder: {unknown[0]}"
            )
        return episodes
    loaded = [load_scene(path) for path in scenes.values()]
    return list(generate_episodes(loaded, per_scene, seed))


def _pool_map(workers: int, function, tasks: list[tuple]) -> Iterator:
    """Results of `function(*task)` as they finish (in order when `workers` is 1)."""
    if workers <= 1:
        for task in tasks:
            yield function(*task)
        return
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(function, *task) for task in tasks]
        for future in as_completed(futures):
            yield future.result()


def run_bench(
    scenes: str | os.PathLike,
    out: str | os.PathLike,
    methods: str | Sequence[str],
    *,
    episodes: str | os.PathLike | None = None,
    per_scene: int = 3,
    seed: int = 0,
    vlm: str = "offline",
    vlm_config: VLMConfig | None = None,
    limit: int | None = None,
    workers: int = 1,
) -> dict:
    """Run the bench (module docstring); returns the summary (also in summary.json)."""
    chosen = resolve_methods(methods if isinstance(methods, str) else list(methods))
    if workers < 1:
        raise InputError(f"workers must be >= 1 (got {workers})")
    if limit is not None and limit < 1:
        raise InputError(f"limit must be >= 1 (got {limit})")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    scene_files = {path.stem: str(path) for path in scene_paths(scenes)}
    all_episodes = _episodes(scene_files, episodes, per_scene, seed)[:limit]
    if not all_episodes:
        raise InputError(f"{scenes}: no usable episode in these scenes")
    save_episodes(all_episodes, out / "episodes.jsonl")
    depths = tuple(sorted({m.sst_depth for m in chosen if m.kind == "heven"}))
    job = BenchJob(scene_files, str(out / "cache"), seed, vlm, vlm_config or VLMConfig(), depths)

    results = out / RESULTS
    finished = read_results(results)
    _write_rows(results, finished)  # without a line torn by an interruption
    done = {(r["episode"], r["method"]) for r in finished}
    todo = [(e, m) for e in all_episodes for m in chosen if (e.id, m.name) not in done]
    needed = sorted({e.scene_id for e, m in todo if m.kind == "heven"})
    memory_tasks = [(job, scene_id) for scene_id in needed]
    for _ in progress(_pool_map(workers, build_memory, memory_tasks), len(memory_tasks), "memory"):
        pass
    tasks = [(job, e, m) for e, m in todo]
    for row in progress(_pool_map(workers, run_task, tasks), len(tasks), "episodes"):
        _append(results, row)

    order = {e.id: i for i, e in enumerate(all_episodes)}
    rank = {m.name: i for i, m in enumerate(chosen)}
    rows = [r for r in read_results(results) if r["episode"] in order and r["method"] in rank]
    rows.sort(key=lambda r: (order[r["episode"]], rank[r["method"]]))
    _write_rows(results, rows)
    summary = summarize(rows, [m.name for m in chosen])
    write_json_atomic(out / "summary.json", summary)
    command = (
        f"heven bench --scenes {scenes} --methods {','.join(m.name for m in chosen)} "
        f"--per-scene {per_scene} --seed {seed} --vlm {vlm} --out {out}"
    )
    report = report_markdown(summary, f"HEVEN bench: {len(all_episodes)} episodes", command)
    write_bytes_atomic(out / "report.md", report.encode("utf-8"))
    return summary
