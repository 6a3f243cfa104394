"""Importers of houses made elsewhere: ProcTHOR house JSON and AI2-THOR scene metadata."""

from heven.world.importers.ai2thor_metadata import AI2THOR_KINDS, import_ai2thor_metadata
from heven.world.importers.assembly import ImportConfig
from heven.world.importers.procthor import import_procthor
from heven.world.importers.report import ImportIssue, ImportReport

__all__ = [
    "AI2THOR_KINDS",
    "ImportConfig",
    "ImportIssue",
    "ImportReport",
    "import_ai2thor_metadata",
    "import_procthor",
]
