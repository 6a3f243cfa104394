"""SST files: round trip, atomic saves, and one clear error for bad files."""

import json
import os

import numpy as np
import pytest
from tests.agent.sst.conftest import EchoVLM, bedroom_and_office

from heven.agent.sst import io as sst_io
from heven.agent.sst.build import SSTConfig, build_sst
from heven.agent.sst.model import SST
from heven.core import InputError


@pytest.fixture(params=[0, 3])
def sst(request, grid, rooms):
    return build_sst(bedroom_and_office(), grid, rooms, EchoVLM(), SSTConfig(depth=request.param))


def assert_same(a: SST, b: SST) -> None:
    assert a.depth == b.depth and a.usage == b.usage and a.reach == b.reach
    assert a.nodes.keys() == b.nodes.keys()
    for node_id, x in a.nodes.items():
        y = b.nodes[node_id]
        assert (x.kind, x.parent, x.children, x.caption) == (
            y.kind,
            y.parent,
            y.children,
            y.caption,
        )
        np.testing.assert_allclose(x.center, y.center)
        for e, f in zip(
            ([x.key] if x.key else []) + x.members,
            ([y.key] if y.key else []) + y.members,
            strict=True,
        ):
            assert (e.id, e.label, e.attributes, e.box, e.n_views) == (
                f.id,
                f.label,
                f.attributes,
                f.box,
                f.n_views,
            )
            assert e.confidence == f.confidence
            np.testing.assert_array_equal(e.embedding, f.embedding)


def test_round_trip(sst, tmp_path):
    path = tmp_path / "home.sst"
    sst.save(path)
    loaded = SST.load(path)
    assert_same(sst, loaded)
    assert sst.size_bytes() == path.stat().st_size


def test_a_save_killed_mid_write_leaves_the_old_file_intact(sst, tmp_path, monkeypatch):
    path = tmp_path / "home.sst"
    sst.save(path)
    before = path.read_bytes()
    changed = sst.remove_leaves([sst.leaves()[0].id])
    real_fdopen = os.fdopen

    class Dying:
        def __init__(self, handle):
            self.handle = handle

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.handle.close()

        def write(self, data):
            self.handle.write(data[: len(data) // 2])
            self.handle.flush()
            raise KeyboardInterrupt("killed mid-write")

    monkeypatch.setattr(os, "fdopen", lambda fd, mode: Dying(real_fdopen(fd, mode)))
    with pytest.raises(KeyboardInterrupt):
        changed.save(path)
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert_same(sst, SST.load(path))
    assert [p.name for p in tmp_path.iterdir()] == ["home.sst"]  # no temporary file left


def _rewrite_document(path, edit):
    with np.load(path) as archive:
        document = json.loads(archive["document"].tobytes())
        embeddings = archive["embeddings"]
    edit(document)
    raw = np.frombuffer(json.dumps(document).encode(), np.uint8)
    with open(path, "wb") as handle:
        np.savez(handle, document=raw, embeddings=embeddings)


def test_corrupted_foreign_and_future_files_give_one_line_errors(sst, tmp_path):
    path = tmp_path / "home.sst"
    sst.save(path)
    truncated = tmp_path / "truncated.sst"
    truncated.write_bytes(path.read_bytes()[:200])
    with pytest.raises(InputError, match=r"truncated\.sst: not a readable SST file") as err:
        SST.load(truncated)
    assert "\n" not in str(err.value)
    with pytest.raises(InputError, match=r"missing\.sst: not a readable SST file"):
        SST.load(tmp_path / "missing.sst")
    future = tmp_path / "future.sst"
    future.write_bytes(path.read_bytes())
    _rewrite_document(future, lambda d: d.update(version=sst_io.SST_VERSION + 1))
    with pytest.raises(InputError, match=rf"version: {sst_io.SST_VERSION + 1} is newer than"):
        SST.load(future)
    older = tmp_path / "older.sst"
    older.write_bytes(path.read_bytes())
    _rewrite_document(older, lambda d: d.update(version=sst_io.SST_VERSION - 1))
    with pytest.raises(InputError, match=r"older\.sst: version: 1 is older .*heven sst build"):
        SST.load(older)
    foreign = tmp_path / "foreign.sst"
    foreign.write_bytes(path.read_bytes())
    _rewrite_document(foreign, lambda d: d.update(format="heven-object-map"))
    with pytest.raises(InputError, match="format: not a heven-sst file"):
        SST.load(foreign)
    broken = tmp_path / "broken.sst"
    broken.write_bytes(path.read_bytes())
    _rewrite_document(broken, lambda d: d["nodes"][0].pop("children"))
    with pytest.raises(InputError, match=r"broken\.sst: malformed SST: KeyError"):
        SST.load(broken)
