import pytest

from heven.vlm.latency import TABLE_2, LatencyModel, fit_latency_model
from heven.vlm.tokens import image_tokens, message_tokens, text_tokens


def test_o200k_counts_match_known_gpt4o_tokenization():
    assert text_tokens("hello world") == 2
    assert text_tokens("") == 0


@pytest.mark.parametrize(
    ("size", "detail", "tokens"),
    [
        ((2048, 4096), "high", 1105),  # OpenAI's worked example: 768 x 1536 -> 6 tiles
        ((1024, 1024), "high", 765),  # 768 x 768 -> 4 tiles
        ((512, 512), "high", 255),  # not scaled up -> 1 tile
        ((4096, 4096), "low", 85),
    ],
)
def test_image_tokens_follow_the_tile_rule(size, detail, tokens):
    assert image_tokens(*size, detail) == tokens


def test_message_tokens_add_chat_framing_and_images():
    text_only = [{"role": "user", "content": "hello world"}]
    assert message_tokens(text_only, []) == 3 + (3 + 1 + 2)
    with_image = [
        {
            "role": "user",
            "content": [
                {"type": "text", "text": "hello world"},
                {"type": "image_url", "image_url": {"url": "data:,", "detail": "high"}},
            ],
        }
    ]
    assert message_tokens(with_image, [(1024, 1024)]) == 3 + 4 + 2 + 765


def test_latency_fit_reproduces_the_defaults_and_the_table():
    fitted = fit_latency_model()
    assert fitted.base_s == pytest.approx(LatencyModel().base_s, abs=1e-4)
    assert fitted.per_token_s == pytest.approx(LatencyModel().per_token_s, rel=1e-4)
    for row in TABLE_2:
        predicted = row.calls * fitted.base_s + row.tokens * fitted.per_token_s
        assert predicted == pytest.approx(row.seconds, rel=0.2)
    assert LatencyModel(1.0, 0.01).seconds(100, 50) == pytest.approx(2.5)
