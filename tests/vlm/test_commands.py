import json

import pytest

from heven.core import InputError, VLMImage
from heven.vlm import ChatVLM
from heven.vlm.commands import (
    caption_command,
    load_candidates,
    load_png,
    parse_attributes,
    score_command,
    verify_command,
)


@pytest.fixture(autouse=True)
def shared_offline_model(monkeypatch, offline_backend):
    """The commands build their VLM through make_vlm; reuse the session's loaded model."""
    monkeypatch.setattr(
        "heven.vlm.commands.make_vlm", lambda name, config: ChatVLM(offline_backend, config.client)
    )


def write(path, payload):
    path.write_text(json.dumps(payload))
    return str(path)


def test_score_command_returns_the_documented_shape(tmp_path):
    candidates = write(
        tmp_path / "c.json", [{"id": "a", "text": "garage"}, {"id": 2, "text": "desk: wallet"}]
    )
    out = score_command("my wallet", candidates)
    assert set(out) == {"scores", "usage", "latency_s"}
    assert set(out["scores"]) == {"a", "2"} and out["scores"]["2"] > out["scores"]["a"]
    assert (
        set(out["usage"]) == {"input_tokens", "output_tokens"} and out["usage"]["input_tokens"] > 0
    )
    json.dumps(out)


def test_verify_and_caption_commands(tmp_path):
    out = verify_command("brown wallet", "wallet", ["color=brown"])
    assert out["is_target"] is True and out["confidence"] == 1.0
    children = write(tmp_path / "children.json", ["bed: pillow", "nightstand: lamp"])
    assert caption_command(children)["caption"] == "bed, nightstand with pillow, lamp"


@pytest.mark.parametrize(
    ("payload", "message"),
    [
        ({"id": "a"}, "expected a non-empty JSON list"),
        ([{"id": "a"}], r"\[0\].text: must be a string"),
        ([{"id": None, "text": "x"}], r"\[0\].id: must be"),
        ([{"id": "a", "text": "x"}, {"id": "a", "text": "y"}], "ids: must be unique"),
    ],
)
def test_bad_candidate_files_name_file_field_and_reason(tmp_path, payload, message):
    path = write(tmp_path / "bad.json", payload)
    with pytest.raises(InputError, match=message):
        load_candidates(path)


def test_unreadable_inputs_raise_input_errors(tmp_path):
    with pytest.raises(InputError, match="cannot read"):
        load_candidates(tmp_path / "missing.json")
    (tmp_path / "broken.json").write_text("[{")
    with pytest.raises(InputError, match="not valid JSON"):
        load_candidates(tmp_path / "broken.json")
    with pytest.raises(InputError, match="KEY=VALUE"):
        parse_attributes(["brown"])


def test_png_crops_are_read_with_their_size(tmp_path):
    import numpy as np

    image = VLMImage.from_rgb(np.zeros((6, 9, 3), np.uint8))
    (tmp_path / "crop.png").write_bytes(image.data)
    assert load_png(tmp_path / "crop.png") == image
    (tmp_path / "no.png").write_bytes(b"GIF89a")
    with pytest.raises(InputError, match="not a PNG"):
        load_png(tmp_path / "no.png")
