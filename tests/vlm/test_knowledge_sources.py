"""Honesty rule: the offline VLM knows only its language model and the Housekeep data; it never
reads the generator's tables, the procthor package's statistics or any scene file."""

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import heven.vlm

# Run in a fresh interpreter: an audit hook records every file the offline VLM opens while it
# loads and answers each operation (audit hooks cannot be removed, so not in this process).
PROBE = textwrap.dedent(
    """
    import json, sys
    opened = []
    sys.addaudithook(lambda event, args: opened.append(str(args[0]))
                     if event == "open" and isinstance(args[0], str) else None)
    from heven.core import Candidate, ObjectView
    from heven.vlm.factory import make_vlm
    from heven.vlm.config import VLMConfig
    vlm = make_vlm("offline", VLMConfig())
    vlm.parse_query("find my brown leather wallet")
    vlm.score("find my keys", [Candidate("a", "side table: bowl"), Candidate("b", "bathtub")])
    vlm.verify("my brown wallet", ObjectView("wallet", {"color": "brown"}))
    vlm.caption(["sofa: remote control", "coffee table: mug"])
    print(json.dumps(opened))
    """
)


def test_the_offline_vlm_opens_no_generator_table_procthor_file_or_scene():
    done = subprocess.run(
        [sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=120, check=True
    )
    opened = [Path(p) for p in json.loads(done.stdout.strip().splitlines()[-1])]
    assert opened, "the probe saw no file opened at all: the audit hook did not work"
    forbidden = [
        p
        for p in opened
        if "procthor" in p.parts
        or (p.parent.name == "data" and p.parent.parent.name == "world")
        or p.name.startswith(("multi-room-", "single-room-", "ai2thor-"))
    ]
    assert forbidden == []
    # and what it does read of its own is the shipped Housekeep-derived data
    assert any(p.parent == Path(heven.vlm.__file__).parent / "data" for p in opened)


def test_no_vlm_module_names_the_generator_or_procthor():
    sources = Path(heven.vlm.__file__).parent.rglob("*.py")
    offenders = [
        str(path)
        for path in sources
        if any(word in path.read_text() for word in ("procthor", "generator.toml", "heven.world"))
    ]
    assert offenders == []
