import pytest

from heven.core import ConfigError
from heven.vlm import OpenAIConfig, VLMConfig, load_vlm_config, make_vlm


def test_toml_overrides_nested_fields(tmp_path):
    path = tmp_path / "vlm.toml"
    path.write_text(
        'backend = "openai"\n[client]\ndeadline_s = 5.0\n'
        '[offline.latency]\nbase_s = 1.5\n[openai]\nmodel = "llama"\n'
    )
    config = load_vlm_config(path)
    assert config.backend == "openai"
    assert config.client.deadline_s == 5.0
    assert config.client.max_attempts == VLMConfig().client.max_attempts
    assert config.offline.latency.base_s == 1.5
    assert config.openai.model == "llama"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[client]\ndeadline = 3\n", "unknown field 'deadline'"),
        ('backend = "gpt"\n', "backend 'gpt'"),
        ("[replay]\nmode = 'rewind'\n", "mode 'rewind'"),
        ("[faults]\ntimeout = 0.9\nhttp_429 = 0.9\n", "sum to at most 1"),
        ("[client\n", "not valid TOML"),
    ],
)
def test_bad_config_raises_one_clear_config_error(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_vlm_config(path)


def test_endpoint_settings_come_from_the_environment(monkeypatch):
    monkeypatch.setenv("HEVEN_VLM_BASE_URL", "http://127.0.0.1:9/v1")
    monkeypatch.setenv("HEVEN_VLM_MODEL", "qwen")
    monkeypatch.delenv("HEVEN_VLM_API_KEY", raising=False)
    monkeypatch.setenv("OPENAI_API_KEY", "sk-secret-123")
    resolved = OpenAIConfig().resolved()
    assert (resolved.base_url, resolved.model, resolved.api_key) == (
        "http://127.0.0.1:9/v1",
        "qwen",
        "sk-secret-123",
    )
    assert "sk-secret" not in repr(resolved)
    assert OpenAIConfig(model="explicit").resolved().model == "explicit"


def test_openai_without_key_or_url_is_a_config_error(monkeypatch):
    for name in ("HEVEN_VLM_BASE_URL", "HEVEN_VLM_API_KEY", "OPENAI_API_KEY"):
        monkeypatch.delenv(name, raising=False)
    with pytest.raises(ConfigError, match="no API key"):
        make_vlm("openai")
    with pytest.raises(ConfigError, match="unknown VLM backend"):
        make_vlm("gemini")
