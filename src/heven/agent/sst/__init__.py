"""The spatial semantic tree (paper Sec. 3.2): HEVEN's memory of rooms, areas and pillars.

`build_sst` assembles it bottom-up from the object map on the agent's floor grid and rooms;
`SSTUpdater` keeps it current from observations; `SST.save` / `SST.load` persist it;
`render_text` / `render_png` show it.
"""

from heven.agent.sst.build import SSTBuilder, SSTConfig, build_sst, entities_of
from heven.agent.sst.io import SST_VERSION, load_sst, save_sst
from heven.agent.sst.model import SST, Entity, NodeKind, SSTNode
from heven.agent.sst.render import render_png, render_text
from heven.agent.sst.support import SupportConfig
from heven.agent.sst.update import (
    Sighting,
    SSTUpdater,
    UpdateConfig,
    UpdateReport,
    view_state,
    view_states,
)

__all__ = [
    "SST",
    "SST_VERSION",
    "Entity",
    "NodeKind",
    "SSTBuilder",
    "SSTConfig",
    "SSTNode",
    "SSTUpdater",
    "Sighting",
    "SupportConfig",
    "UpdateConfig",
    "UpdateReport",
    "build_sst",
    "entities_of",
    "load_sst",
    "render_png",
    "render_text",
    "save_sst",
    "view_state",
    "view_states",
]
