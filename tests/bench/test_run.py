"""run_bench: resumable results, same seed same file, summaries and the report."""

import json

import pytest

import heven.bench.run as bench_run
from heven.agent.sst import SST
from heven.bench.methods import resolve_methods
from heven.bench.report import report_markdown, summarize
from heven.core import InputError
from heven.world.scene import save_scene


@pytest.fixture
def scenes(tmp_path, two_rooms):
    folder = tmp_path / "scenes"
    save_scene(two_rooms, folder / f"{two_rooms.id}.json")
    return folder


def run(scenes, out):
    return bench_run.run_bench(scenes, out, "oracle", per_scene=3, seed=1)


def test_an_interrupted_run_resumes_and_ends_with_the_same_results(scenes, tmp_path, monkeypatch):
    full = tmp_path / "full"
    summary = run(scenes, full)
    lines = (full / "results.jsonl").read_text().splitlines()
    assert len(lines) == 3 and summary["methods"]["oracle"]["episodes"] == 3

    # An interrupted run: one finished row, then a line torn by the interruption.
    cut = tmp_path / "cut"
    cut.mkdir()
    (cut / "results.jsonl").write_text(lines[0] + "\n" + lines[1][:25])
    ran = []
    original = bench_run.run_task
    monkeypatch.setattr(
        bench_run, "run_task", lambda job, e, m: ran.append(e.id) or original(job, e, m)
    )
    run(scenes, cut)
    assert len(ran) == 2  # only the episodes not finished before
    assert (cut / "results.jsonl").read_text() == (full / "results.jsonl").read_text()
    assert json.loads((cut / "summary.json").read_text()) == summary


def test_unknown_methods_and_bad_counts_are_input_errors(scenes, tmp_path):
    with pytest.raises(InputError, match="unknown method 'heaven'"):
        resolve_methods("heven,heaven")
    with pytest.raises(InputError, match="workers"):
        bench_run.run_bench(scenes, tmp_path / "o", "oracle", workers=0)
    assert [m.name for m in resolve_methods("oracle, heven ,oracle")] == ["oracle", "heven"]


def _row(method, size, success, waiting, total, d2g=0.0, end="stop", distractor=False):
    return {
        "method": method,
        "size_class": size,
        "success": success,
        "end_reason": end,
        "category_error": distractor,
        "spl": 0.5 if success else 0.0,
        "d2g": d2g,
        "steps": 100.0,
        "search_time": {"total": total, "waiting_vlm": waiting},
        "vlm_tokens": 1000,
        "vlm_seconds": 10.0,
    }


def test_summary_fractions_and_idle_time_over_the_episodes():
    rows = [
        _row("heven", "small", True, 2.0, 100.0),
        _row("heven", "large", False, 8.0, 100.0, d2g=float("inf")),
        _row("oracle", "small", True, 0.0, 20.0),
    ]
    summary = summarize(rows, ["heven", "oracle"])
    heven = summary["methods"]["heven"]
    assert heven["episodes"] == 2 and heven["sr"] == 0.5 and heven["spl"] == 0.25
    assert heven["idle_fraction"] == pytest.approx(10.0 / 200.0)
    assert heven["d2g"] == 0.0  # the unreachable end is left out
    assert heven["by_size"]["small"]["sr"] == 1.0 and heven["by_size"]["medium"] == {"episodes": 0}
    text = report_markdown(summary)
    assert "| heven | 2 | 50.0 | 0.250 | 0.00 | 100 | 0.0 | 100.0 | 5.0 | 1000 | 10.0 |" in text
    assert "| heven | 0 | - |" in text  # no medium object episode


def test_outcomes_count_how_each_episode_ended():
    rows = [
        _row("heven", "small", True, 0.0, 10.0),
        _row("heven", "small", False, 0.0, 10.0, distractor=True),
        _row("heven", "small", False, 0.0, 10.0),
        _row("heven", "large", False, 0.0, 10.0, end="step_limit"),
        _row("heven", "large", False, 0.0, 10.0, end="gave_up"),
        _row("heven", "large", False, 0.0, 10.0, end="gave_up"),
        _row("heven", "large", False, 0.0, 10.0, end="error"),
    ]
    outcomes = summarize(rows, ["heven"])["methods"]["heven"]["outcomes"]
    assert outcomes == {
        "success": 1,
        "stop_at_distractor": 1,
        "stop_elsewhere": 1,
        "gave_up": 2,
        "step_limit": 1,
        "error": 1,
    }
    text = report_markdown(summarize(rows, ["heven"]))
    assert "| heven | 1 | 1 | 1 | 2 | 1 | 1 |" in text


@pytest.mark.slow
def test_heven_end_to_end_twice_gives_identical_results(scenes, tmp_path):
    """Memory construction, the search on the virtual clock and scoring, in the two-room home;
    the second run reuses the first's memory cache, whose SST file was cut short (a cached SST
    it cannot read is built again), and must write the same results."""
    import shutil

    first, second = tmp_path / "a", tmp_path / "b"
    summary = bench_run.run_bench(scenes, first, "heven,oracle", per_scene=2, seed=0)
    shutil.copytree(first / "cache", second / "cache")
    (sst_file,) = (second / "cache").glob("*/sst-L3.json")
    sst_file.write_bytes(sst_file.read_bytes()[:100])
    bench_run.run_bench(scenes, second, "heven,oracle", per_scene=2, seed=0)
    assert (first / "results.jsonl").read_text() == (second / "results.jsonl").read_text()
    assert SST.load(sst_file).stats() == SST.load(first / sst_file.relative_to(second)).stats()
    heven = summary["methods"]["heven"]
    assert heven["episodes"] == 2 and heven["tokens"] > 0
    rows = bench_run.read_results(first / "results.jsonl")
    assert {r["end_reason"] for r in rows} <= {"stop", "gave_up", "step_limit"}
    assert "| heven | 2 |" in (first / "report.md").read_text()


def test_the_no_memory_baseline_runs_without_building_a_memory(scenes, tmp_path):
    out = tmp_path / "nomem"
    summary = bench_run.run_bench(scenes, out, "no-memory", per_scene=1, seed=0)
    assert summary["methods"]["no-memory"]["episodes"] == 1
    cache = out / "cache"
    assert not cache.exists() or not any(cache.iterdir())  # no exploration, no SST
