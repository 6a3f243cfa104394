"""The `heven` command: exit codes, one-line errors, JSON output."""

import json
import math

import pytest

from heven.cli import main
from heven.world.scene import load_scene


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["scenes", "generate", "--suite", "castle", "--out", "x"], "invalid choice: 'castle'"),
        (["scenes", "generate", "--suite", "multi-room", "--seed", "-3", "--out", "x"], "-3"),
        (["scenes", "generate", "--suite", "multi-room", "--seed", "abc", "--out", "x"], "abc"),
        (["scenes", "generate", "--suite", "multi-room", "--count", "0", "--out", "x"], ">= 1"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(capsys, argv, needle):
    with pytest.raises(SystemExit) as stop:
        main(argv)
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and needle in err


def test_malformed_scene_file_exits_2_naming_file_and_field(capsys, tmp_path, two_rooms_data):
    two_rooms_data["furniture"][0]["box"]["size"][2] = -1.0
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(two_rooms_data))
    code, out, err = run(capsys, "scenes", "validate", str(bad))
    assert code == 2 and out == ""
    assert err.strip().splitlines() == [
        f"heven: error: {bad}: furniture.0.box.size.2: Input should be greater than 0"
    ]


def test_not_json_exits_2(capsys, tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("rooms: []")
    code, _, err = run(capsys, "scenes", "show", str(bad), "--out", str(tmp_path / "x.png"))
    assert code == 2 and "bad.json: (json line 1)" in err


def test_generate_validate_show_round_trip(capsys, tmp_path):
    code, out, _ = run(
        capsys, "scenes", "generate", "--suite", "single-room", "--count", "2", "--seed", "7",
        "--out", str(tmp_path), "--json",
    )  # fmt: skip
    assert code == 0
    paths = json.loads(out)["scenes"]
    assert len(paths) == 2 and all(load_scene(p).meta["suite"] == "single-room" for p in paths)
    code, out, _ = run(capsys, "scenes", "validate", *paths, "--json")
    assert code == 0 and json.loads(out)["valid"] == 2
    png = tmp_path / "room.png"
    code, _, _ = run(capsys, "scenes", "show", paths[0], "--out", str(png))
    assert code == 0 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_episodes_generate(capsys, tmp_path):
    scenes = ["scenes", "generate", "--suite", "single-room", "--seed", "3"]
    run(capsys, *scenes, "--out", str(tmp_path))
    out_file = tmp_path / "episodes.jsonl"
    code, out, _ = run(
        capsys, "episodes", "generate", "--scenes", str(tmp_path), "--per-scene", "4",
        "--seed", "1", "--out", str(out_file), "--json",
    )  # fmt: skip
    assert code == 0 and json.loads(out)["episodes"] == 4 and out_file.exists()
    code, _, err = run(capsys, "episodes", "generate", "--scenes", str(tmp_path / "none"),
                       "--out", str(out_file))  # fmt: skip
    assert code == 2 and "not a folder of scene files" in err


def test_vlm_score_json_shape_and_empty_query(capsys, tmp_path):
    candidates = tmp_path / "candidates.json"
    candidates.write_text(
        json.dumps([{"id": "desk", "text": "desk: laptop, lamp"}, {"id": "tub", "text": "bathtub"}])
    )
    code, out, _ = run(
        capsys, "vlm", "score", "--query", "my laptop", "--candidates", str(candidates), "--json"
    )
    result = json.loads(out)
    assert code == 0 and set(result) >= {"scores", "usage", "latency_s"}
    assert set(result["scores"]) == {"desk", "tub"}
    assert sum(result["scores"].values()) == pytest.approx(1.0)
    assert result["scores"]["desk"] > result["scores"]["tub"]
    assert result["usage"]["input_tokens"] > 0
    code, _, err = run(capsys, "vlm", "score", "--query", " ", "--candidates", str(candidates))
    assert code == 2 and "query" in err


def test_vlm_takes_the_backend_options_of_search_and_bench(capsys, tmp_path):
    ask = ["vlm", "verify", "--query", "my red wallet", "--label", "wallet", "--json"]
    code, out, _ = run(capsys, *ask, "--vlm", "offline")
    assert code == 0 and json.loads(out)["is_target"] is True
    code, _, err = run(capsys, *ask, "--vlm-config", str(tmp_path / "missing.toml"))
    assert code == 2 and "missing.toml" in err


@pytest.mark.slow
def test_explore_then_eval_perception_then_sst(capsys, tmp_path):
    run(capsys, "scenes", "generate", "--suite", "single-room", "--out", str(tmp_path))
    scene = next(tmp_path.glob("*.json"))
    out = tmp_path / "explored"
    code, text, _ = run(capsys, "explore", str(scene), "--out", str(out), "--json")
    summary = json.loads(text)
    assert code == 0 and summary["stop_reason"] == "explored"
    assert summary["coverage"] >= 0.95 and summary["rooms"] == 1 and summary["objects"] > 0
    assert (out / "exploration.png").exists() and (out / "objects.json").exists()
    code, text, _ = run(capsys, "eval", "perception", str(out), "--scene", str(scene), "--json")
    report = json.loads(text)
    assert code == 0 and report["free_space"]["coverage"] == pytest.approx(summary["coverage"])
    assert report["furniture"]["recall"] >= 0.9
    sst = tmp_path / "home.sst"
    code, text, _ = run(capsys, "sst", "build", str(out), "--out", str(sst), "--json")
    built = json.loads(text)
    assert code == 0 and built["depth"] == 3 and built["rooms"] == 1 and built["pillars"] >= 1
    code, text, _ = run(capsys, "sst", "stats", str(sst), "--json")
    stats = json.loads(text)
    assert code == 0 and stats["pillars"] == built["pillars"] and stats["size_mb"] < 1.0
    code, text, _ = run(capsys, "sst", "show", str(sst))
    assert code == 0 and text.count("pillar:") == built["pillars"]


def test_bench_oracle_json_summary_has_the_documented_shape(capsys, tmp_path):
    scenes = tmp_path / "scenes"
    run(capsys, "scenes", "generate", "--suite", "single-room", "--out", str(scenes))
    out = tmp_path / "bench"
    argv = ["bench", "--scenes", str(scenes), "--methods", "oracle", "--per-scene", "2"]
    code, text, _ = run(capsys, *argv, "--out", str(out), "--json")
    oracle = json.loads(text)["methods"]["oracle"]
    assert code == 0 and oracle["episodes"] == 2
    keys = {"sr", "spl", "d2g", "steps", "ce", "search_time_s", "idle_fraction", "tokens", "vlm_s"}
    assert keys <= set(oracle) and set(oracle["by_size"]) <= {"large", "medium", "small"}
    assert 0.0 <= oracle["sr"] <= 1.0 and oracle["tokens"] == 0
    assert (out / "results.jsonl").exists() and (out / "report.md").exists()


@pytest.mark.slow
def test_search_prints_decisions_and_metrics(capsys, tmp_path):
    run(
        capsys,
        "scenes",
        "generate",
        "--suite",
        "single-room",
        "--seed",
        "2",
        "--out",
        str(tmp_path),
    )
    scene = next(tmp_path.glob("*.json"))
    out = tmp_path / "search"
    code, text, _ = run(capsys, "search", str(scene), "--query", "find my keys", "--out", str(out))
    assert code == 0 and "target: keys" in text and "metrics:" in text
    assert (out / "search.png").exists()
    code, _, err = run(capsys, "search", str(scene), "--query", "  ", "--out", str(out))
    assert code == 2 and "query" in err


def test_json_output_is_strict_even_for_an_unreachable_goal():
    from heven.cli import _strict_json

    payload = {"d2g": math.inf, "rows": [1.0, math.nan], "ok": True}
    assert json.loads(json.dumps(_strict_json(payload), allow_nan=False)) == {
        "d2g": None,
        "rows": [1.0, None],
        "ok": True,
    }
