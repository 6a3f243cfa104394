"""What an import changed: every element skipped, approximated or snapped, and why."""

from __future__ import annotations

from collections import Counter
from dataclasses import asdict, dataclass, field
from typing import Literal

IssueKind = Literal["skipped", "approximated", "snapped"]


@dataclass(frozen=True)
class ImportIssue:
    """One element the import did not take over exactly as given.

    kind: "skipped" (not in the scene), "approximated" (in the scene, but some of it guessed
    or simplified) or "snapped" (moved onto its support surface, within the tolerance).
    element: the source's id of the element. unknown_asset: its asset id is not in the asset
    database. reason: one line saying what happened and why.
    """

    kind: IssueKind
    element: str
    reason: str
    unknown_asset: bool = False


@dataclass
class ImportReport:
    """The issues of one imported scene, with the counts of what came in and went out."""

    scene_id: str
    source: str
    source_elements: int = 0
    furniture: int = 0
    objects: int = 0
    issues: list[ImportIssue] = field(default_factory=list)

    def add(self, kind: IssueKind, element: str, reason: str, unknown_asset: bool = False) -> None:
        self.issues.append(ImportIssue(kind, element, reason, unknown_asset))

    def of_kind(self, kind: IssueKind) -> list[ImportIssue]:
        return [issue for issue in self.issues if issue.kind == kind]

    @property
    def unknown_assets(self) -> list[ImportIssue]:
        return [issue for issue in self.issues if issue.unknown_asset]

    def counts(self) -> dict[str, int]:
        """Elements in and out, and issues by kind: a summary line's worth of numbers."""
        kinds = Counter(issue.kind for issue in self.issues)
        return {
            "source_elements": self.source_elements,
            "furniture": self.furniture,
            "objects": self.objects,
            "skipped": kinds["skipped"],
            "approximated": kinds["approximated"],
            "snapped": kinds["snapped"],
            "unknown_assets": len(self.unknown_assets),
        }

    def to_dict(self) -> dict:
        """The report as JSON-ready data: counts, then the issues grouped by kind."""
        grouped: dict[str, list[dict]] = {"skipped": [], "approximated": [], "snapped": []}
        for issue in self.issues:
            entry = asdict(issue)
            grouped[entry.pop("kind")].append(entry)
        return {
            "scene_id": self.scene_id,
            "source": self.source,
            "counts": self.counts(),
            **grouped,
        }
