"""SST files: one NumPy .npz archive (a zip) holding the tree as JSON and the embeddings.

Arrays: "document", the UTF-8 JSON (format "heven-sst", version `SST_VERSION`) as uint8, and
"embeddings", (N, D) float32, row i the embedding of the i-th entity listed in the document.
One file, written through a temporary file and a rename (`core.io.write_bytes_atomic`), so a
crash mid-save leaves the previous file intact. A corrupted file, or one of another format or
another version, raises InputError with one line naming the file and the problem.
"""

from __future__ import annotations

import io
import json
import os
import zipfile
from pathlib import Path

import numpy as np

from heven.agent.sst.model import SST, Entity, SSTNode
from heven.core import Box3D, InputError, Usage
from heven.core.io import write_bytes_atomic

SST_FORMAT = "heven-sst"
SST_VERSION = 2
"""2: captions summarise furniture only; the small objects are listed from the tree
(`SST.describe`). A version-1 tree's captions list its small objects too, so it is not read:
rebuild it."""


def _entity_doc(entity: Entity, row: int) -> dict:
    return {
        "id": entity.id,
        "label": entity.label,
        "attributes": entity.attributes,
        "box": entity.box.to_dict(),
        "embedding_row": row,
        "confidence": entity.confidence,
        "n_views": entity.n_views,
    }


def encode_sst(sst: SST) -> bytes:
    """The file's bytes for `sst`."""
    embeddings: list[np.ndarray] = []

    def entity(e: Entity) -> dict:
        embeddings.append(np.asarray(e.embedding, np.float32))
        return _entity_doc(e, len(embeddings) - 1)

    nodes = []
    for node in sst.nodes.values():
        nodes.append(
            {
                "id": node.id,
                "kind": node.kind,
                "parent": node.parent,
                "children": node.children,
                "caption": node.caption,
                "center": [float(v) for v in node.center],
                "key": None if node.key is None else entity(node.key),
                "members": [entity(m) for m in node.members],
            }
        )
    document = {
        "format": SST_FORMAT,
        "version": SST_VERSION,
        "depth": sst.depth,
        "usage": sst.usage.to_dict(),
        "reach": [[a, b, w] for (a, b), w in sorted(sst.reach.items())],
        "nodes": nodes,
    }
    width = embeddings[0].shape[0] if embeddings else 0
    buffer = io.BytesIO()
    np.savez_compressed(
        buffer,
        document=np.frombuffer(json.dumps(document).encode("utf-8"), np.uint8),
        embeddings=np.array(embeddings, np.float32).reshape(len(embeddings), width),
    )
    return buffer.getvalue()


def save_sst(sst: SST, path: str | os.PathLike) -> None:
    """Write `sst` to `path` atomically."""
    write_bytes_atomic(path, encode_sst(sst))


def load_sst(path: str | os.PathLike) -> SST:
    """Read an SST file; InputError naming the file for anything unreadable."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as archive:
            raw, embeddings = archive["document"], archive["embeddings"]
        document = json.loads(raw.tobytes().decode("utf-8"))
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as err:
        raise InputError(f"{path}: not a readable SST file ({type(err).__name__}: {err})") from None
    if not isinstance(document, dict) or document.get("format") != SST_FORMAT:
        raise InputError(f"{path}: format: not a {SST_FORMAT} file")
    version = document.get("version")
    if not isinstance(version, int) or version < 1:
        raise InputError(f"{path}: version: {version!r} is not a version number")
    if version > SST_VERSION:
        raise InputError(
            f"{path}: version: {version} is newer than this HEVEN reads ({SST_VERSION})"
        )
    if version < SST_VERSION:
        raise InputError(
            f"{path}: version: {version} is older than this HEVEN reads ({SST_VERSION}); "
            "rebuild it with `heven sst build`"
        )
    try:
        return _decode(document, embeddings)
    except (KeyError, TypeError, IndexError, ValueError) as err:
        raise InputError(f"{path}: malformed SST: {type(err).__name__}: {err}") from None


def _decode(document: dict, embeddings: np.ndarray) -> SST:
    def entity(doc: dict) -> Entity:
        box = doc["box"]
        return Entity(
            id=str(doc["id"]),
            label=str(doc["label"]),
            attributes={str(k): str(v) for k, v in doc["attributes"].items()},
            box=Box3D(tuple(map(float, box["center"])), tuple(map(float, box["size"])), box["yaw"]),
            embedding=embeddings[int(doc["embedding_row"])].copy(),
            confidence=float(doc["confidence"]),
            n_views=int(doc["n_views"]),
        )

    nodes = {}
    for doc in document["nodes"]:
        nodes[doc["id"]] = SSTNode(
            id=str(doc["id"]),
            kind=doc["kind"],
            parent=doc["parent"],
            children=[str(c) for c in doc["children"]],
            caption=str(doc["caption"]),
            center=np.array(doc["center"], dtype=float).reshape(2),
            key=None if doc["key"] is None else entity(doc["key"]),
            members=[entity(m) for m in doc["members"]],
        )
    for node in nodes.values():
        if node.parent is not None and node.id not in nodes[node.parent].children:
            raise ValueError(f"node {node.id!r} is not among its parent's children")
    reach = {(str(a), str(b)): float(w) for a, b, w in document["reach"]}
    return SST(nodes, int(document["depth"]), reach, Usage(**document["usage"]))
