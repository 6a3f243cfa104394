"""The scene model and its JSON file format (documented field by field in docs/scene-format.md).

A scene is ground truth: rooms with floor polygons, walls, doors, furniture as oriented boxes
with the surfaces that support things, and small objects with their instance attributes and
the furniture that supports or contains them. Only `heven.world` and `heven.bench` read it.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from heven.core import TARGET_CATEGORIES, Box3D, SceneFormatError
from heven.core.io import write_json_atomic

SCENE_FORMAT = "heven-scene"
SCENE_VERSION = 1

Vec2 = Annotated[list[float], Field(min_length=2, max_length=2)]
Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Positive3 = Annotated[list[Annotated[float, Field(gt=0)]], Field(min_length=3, max_length=3)]

ROOM_TYPES = (
    "kitchen",
    "living_room",
    "bedroom",
    "bathroom",
    "office",
    "dining_room",
    "hallway",
)


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class BoxSpec(_Model):
    """An oriented box: centre and full size in metres, yaw in radians about z."""

    center: Vec3
    size: Positive3
    yaw: float = 0.0

    def to_box(self) -> Box3D:
        return Box3D(tuple(self.center), tuple(self.size), self.yaw)  # type: ignore[arg-type]


class Room(_Model):
    id: str = Field(min_length=1)
    type: str = Field(min_length=1)
    polygon: Annotated[list[Vec2], Field(min_length=3)]


class Wall(_Model):
    """A straight wall segment from `a` to `b` (door openings are gaps between segments)."""

    id: str = Field(min_length=1)
    a: Vec2
    b: Vec2
    thickness: float = Field(default=0.1, gt=0)
    height: float = Field(default=2.5, gt=0)


class Door(_Model):
    """An opening of `width` metres centred at `center` joining two rooms (or a room and
    "outside"); `yaw` is the direction of the wall it cuts."""

    id: str = Field(min_length=1)
    rooms: Annotated[list[str], Field(min_length=2, max_length=2)]
    center: Vec2
    width: float = Field(gt=0)
    yaw: float = 0.0


class Surface(_Model):
    """A horizontal surface of a piece of furniture at world height `z`.

    relation "on": things rest on top of it (a table top); "in": it is a level inside the
    furniture (a shelf board, a drawer or cabinet floor) and `clearance` is the free height
    above it.
    """

    name: str = Field(min_length=1)
    z: float
    relation: Literal["on", "in"] = "on"
    clearance: float | None = Field(default=None, gt=0)


class Furniture(_Model):
    """A stationary piece of furniture.

    shape: how it is built in MuJoCo: "solid" (one box), "table" (top slab and legs) or
    "shelf" (open-front shelving: boards, sides and back). container: "shelves", "drawers",
    "cabinet" or null, saying whether and how it contains things.
    """

    id: str = Field(min_length=1)
    category: str = Field(min_length=1)
    room: str | None = None
    box: BoxSpec
    shape: Literal["solid", "table", "shelf"] = "solid"
    container: Literal["shelves", "drawers", "cabinet"] | None = None
    surfaces: list[Surface] = Field(default_factory=list)
    asset: str | None = None

    def surface(self, name: str) -> Surface:
        for surface in self.surfaces:
            if surface.name == name:
                return surface
        raise KeyError(name)


class Support(_Model):
    """How a small object is held: on or in `furniture`, at the surface named `surface`."""

    furniture: str = Field(min_length=1)
    relation: Literal["on", "in"] = "on"
    surface: str = "top"


class SmallObject(_Model):
    """A small movable object. `support` is null for an object lying on the floor."""

    id: str = Field(min_length=1)
    category: str = Field(min_length=1)
    attributes: dict[str, str] = Field(default_factory=dict)
    box: BoxSpec
    support: Support | None = None
    room: str | None = None
    asset: str | None = None

    @property
    def is_target_category(self) -> bool:
        return self.category in TARGET_CATEGORIES

    @property
    def description(self) -> str:
        """Attributes and category in words, e.g. "brown leather wallet with a zip"."""
        attrs = self.attributes
        words = [attrs.get("color", ""), attrs.get("material", ""), self.category]
        text = " ".join(w for w in words if w)
        return f"{text} {attrs['detail']}" if attrs.get("detail") else text


class Scene(_Model):
    """A whole home. `meta` records how it was made (generator, seed, suite, parameters)."""

    format: Literal["heven-scene"] = SCENE_FORMAT
    version: int = SCENE_VERSION
    id: str = Field(min_length=1)
    meta: dict = Field(default_factory=dict)
    rooms: Annotated[list[Room], Field(min_length=1)]
    walls: list[Wall] = Field(default_factory=list)
    doors: list[Door] = Field(default_factory=list)
    furniture: list[Furniture] = Field(default_factory=list)
    objects: list[SmallObject] = Field(default_factory=list)

    @field_validator("version")
    @classmethod
    def _known_version(cls, version: int) -> int:
        if version > SCENE_VERSION:
            raise ValueError(f"version {version} is newer than this HEVEN reads ({SCENE_VERSION})")
        if version < 1:
            raise ValueError("version must be >= 1")
        return version

    def furniture_by_id(self) -> dict[str, Furniture]:
        return {f.id: f for f in self.furniture}

    def object_by_id(self, object_id: str) -> SmallObject:
        for obj in self.objects:
            if obj.id == object_id:
                return obj
        raise KeyError(object_id)

    def room_by_id(self) -> dict[str, Room]:
        return {r.id: r for r in self.rooms}

    def without_categories(self, categories: set[str] | frozenset[str]) -> Scene:
        """This scene with every small object of the given categories removed."""
        kept = [o for o in self.objects if o.category not in categories]
        return self.model_copy(update={"objects": kept})

    def memory_construction_view(self) -> Scene:
        """The scene as the robot explores it to build memory (paper Sec. 5.1): every object
        of a target category (targets and their same-category distractors) removed."""
        return self.without_categories(frozenset(TARGET_CATEGORIES))


def _field_path(loc: tuple) -> str:
    return ".".join(str(part) for part in loc) or "(root)"


def parse_scene(data: dict | str, source: str = "<scene>") -> Scene:
    """Validate `data` (a dict or a JSON string) as a scene; raise SceneFormatError naming the
    first offending field."""
    try:
        if isinstance(data, str):
            return Scene.model_validate_json(data)
        return Scene.model_validate(data)
    except ValidationError as err:
        first = err.errors()[0]
        raise SceneFormatError(source, _field_path(first["loc"]), first["msg"]) from None


def load_scene(path: str | os.PathLike) -> Scene:
    """Read and validate a scene file; raise SceneFormatError on any problem."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise SceneFormatError(str(path), "(file)", err.strerror or str(err)) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise SceneFormatError(str(path), f"(json line {err.lineno})", err.msg) from None
    if not isinstance(data, dict):
        raise SceneFormatError(str(path), "(root)", "a scene file holds one JSON object")
    return parse_scene(data, str(path))


def save_scene(scene: Scene, path: str | os.PathLike) -> None:
    """Write a scene file atomically."""
    write_json_atomic(path, scene.model_dump(mode="json"))
