"""Depth-camera ray casting of a MuJoCo model's boxes and planes, compiled with numba.

Per pixel it computes what `mujoco.mj_ray` computes for box and plane geoms: the nearest hit
at ray parameter t >= 0 along a unit-depth direction, so t is the z-depth. But a frame is cast
face by face instead of ray by ray: a box contributes its six rectangular faces, a plane geom
its one front face. A face is tried only if it can be hit: a plane from its front side only
(as in MuJoCo), a box from outside only through a face turned towards the camera, from inside
(where MuJoCo reports the exit face) through all six. The face is clipped to the half-space in
front of the camera and projected, and the pixels of its projected bounding rectangle (plus
one pixel of margin) are tested: ray/plane parameter t, then whether the hit lies inside the
rectangle. The nearest hit per pixel wins. The test inside the rectangle is exact, so the
projection only bounds which pixels are tried.

A hit beyond max_depth reads "no measurement" whatever lies behind it, as does no hit, so a
face whose nearest corner is beyond max_depth is skipped (the z-depth over a planar face is
smallest at a corner): every hit on it would read nothing and it hides nothing nearer.

Geometry is taken once, from an `MjData` after `mj_kinematics`: the scene is static while
sensing (the camera's own MjData never moves; see `sensor.DepthCamera`). Geoms of an excluded
body, and geoms `mj_ray` ignores (alpha 0 without a material, or an alpha-0 material), are
left out. A model with any other ray-visible geom type (sphere, cylinder, mesh, ...) is
refused with `UnsupportedGeometry`, so the caller can fall back to `mj_multiRay`.

numba is an optional dependency: `available()` says whether it imports; the kernel is
compiled on first use (about 5 s) and cached on disk by numba (later processes load it in
well under a second). It releases the GIL while it runs.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import mujoco
import numpy as np

from heven.core import CameraIntrinsics, HevenError

_BOX = int(mujoco.mjtGeom.mjGEOM_BOX)
_PLANE = int(mujoco.mjtGeom.mjGEOM_PLANE)
_NEAR = 1e-9  # m: faces are clipped to z >= _NEAR in the camera frame before projecting


class UnsupportedGeometry(HevenError):
    """The model has a ray-visible geom that is neither a box nor a plane."""


def available() -> bool:
    """Whether numba imports (the face caster needs it)."""
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


@dataclass(frozen=True)
class Faces:
    """Rectangular faces in world coordinates, (F, 3) or (F,) arrays.

    A face is the rectangle center + s * axis1 + r * axis2 for |s| <= half1, |r| <= half2,
    with outward normal `normal`. geom: the MuJoCo geom it belongs to. solid: index into the
    box arrays (box_center, box_rotation (B, 3, 3) columns = local axes, box_half) of the box
    it bounds, or -1 for a plane (one-sided).
    """

    center: np.ndarray
    axis1: np.ndarray
    axis2: np.ndarray
    normal: np.ndarray
    half1: np.ndarray
    half2: np.ndarray
    geom: np.ndarray
    solid: np.ndarray
    box_center: np.ndarray
    box_rotation: np.ndarray
    box_half: np.ndarray

    def __len__(self) -> int:
        return len(self.geom)


def ray_visible_geoms(model: mujoco.MjModel, exclude_body: int = -1) -> np.ndarray:
    """Geom ids `mj_ray` can hit with every geom group enabled, static geoms included and
    `exclude_body`'s geoms left out (MuJoCo skips alpha-0 geoms and alpha-0 materials)."""
    matid = model.geom_matid
    alpha = model.geom_rgba[:, 3].copy()
    textured = matid >= 0
    alpha[textured] = model.mat_rgba[matid[textured], 3]
    keep = (model.geom_bodyid != exclude_body) & (alpha != 0)
    return np.flatnonzero(keep)


def scene_faces(model: mujoco.MjModel, data: mujoco.MjData, exclude_body: int = -1) -> Faces:
    """The faces of every ray-visible geom at the poses in `data` (kinematics done)."""
    centers, axes1, axes2, normals, halves1, halves2, geoms, solids = ([] for _ in range(8))
    box_centers, box_rotations, box_halves = [], [], []
    for g in ray_visible_geoms(model, exclude_body):
        kind, size = int(model.geom_type[g]), model.geom_size[g]
        pos, rot = data.geom_xpos[g].copy(), data.geom_xmat[g].reshape(3, 3).copy()
        if kind == _PLANE:
            # MuJoCo: a plane is finite for rays where its size is positive (0 = infinite)
            half = [size[i] if size[i] > 0 else 1e9 for i in (0, 1)]
            faces = [(pos, rot[:, 0], rot[:, 1], rot[:, 2], half[0], half[1])]
            solid = -1
        elif kind == _BOX:
            faces = []
            for i in range(3):
                j, k = (i + 1) % 3, (i + 2) % 3
                for side in (-1.0, 1.0):
                    normal = side * rot[:, i]
                    faces.append(
                        (pos + size[i] * normal, rot[:, j], rot[:, k], normal, *size[[j, k]])
                    )
            solid = len(box_centers)
            box_centers.append(pos)
            box_rotations.append(rot)
            box_halves.append(size.copy())
        else:
            name = mujoco.mjtGeom(kind).name.removeprefix("mjGEOM_").lower()
            raise UnsupportedGeometry(f"geom {g} is a {name}; the face caster casts boxes, planes")
        for center, a1, a2, normal, h1, h2 in faces:
            centers.append(center)
            axes1.append(a1)
            axes2.append(a2)
            normals.append(normal)
            halves1.append(h1)
            halves2.append(h2)
            geoms.append(g)
            solids.append(solid)

    def stack(rows: list, width: int) -> np.ndarray:
        return np.array(rows, dtype=np.float64).reshape(-1, width)

    return Faces(
        center=stack(centers, 3),
        axis1=stack(axes1, 3),
        axis2=stack(axes2, 3),
        normal=stack(normals, 3),
        half1=np.array(halves1, dtype=np.float64),
        half2=np.array(halves2, dtype=np.float64),
        geom=np.array(geoms, dtype=np.int32),
        solid=np.array(solids, dtype=np.int32),
        box_center=stack(box_centers, 3),
        box_rotation=np.array(box_rotations, dtype=np.float64).reshape(-1, 3, 3),
        box_half=stack(box_halves, 3),
    )


class FaceCaster:
    """Casts one ray per pixel of `intrinsics` into `faces` and reads them as a depth camera
    with range [min_depth, max_depth]: `cast` returns (N,) float32 z-depths, NaN where the
    nearest hit is out of range or there is none, and (N,) int32 `instance[geom]` of the hit
    geom, 0 there (pixels row-major). `instance`: (ngeom,) int32."""

    def __init__(
        self,
        faces: Faces,
        intrinsics: CameraIntrinsics,
        min_depth: float,
        max_depth: float,
        instance: np.ndarray,
    ) -> None:
        self.faces = faces
        self.intrinsics = intrinsics
        self.min_depth, self.max_depth = float(min_depth), float(max_depth)
        self.instance = np.ascontiguousarray(instance, dtype=np.int32)
        self._kernel = _kernel()
        self._inside = np.zeros(len(faces.box_half), dtype=np.bool_)
        i = intrinsics
        self._xs = (np.arange(i.width) - i.cx) / i.fx  # ray x per column, as ray_directions
        self._ys = (np.arange(i.height) - i.cy) / i.fy  # ray y per row
        # the farthest a hit within max_depth can be from the camera (corner pixels' rays)
        longest = np.sqrt(1.0 + (self._xs**2).max() + (self._ys**2).max())
        self._reach = self.max_depth * float(longest)
        n = i.width * i.height
        self._t = np.empty(n, dtype=np.float64)
        self._geom = np.empty(n, dtype=np.int32)

    def cast(self, world_from_camera: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        f, i = self.faces, self.intrinsics
        depth = np.empty(i.width * i.height, dtype=np.float32)
        ids = np.empty(i.width * i.height, dtype=np.int32)
        self._kernel(
            np.ascontiguousarray(world_from_camera[:3, :3], dtype=np.float64),
            np.ascontiguousarray(world_from_camera[:3, 3], dtype=np.float64),
            f.center,
            f.axis1,
            f.axis2,
            f.normal,
            f.half1,
            f.half2,
            f.geom,
            f.solid,
            f.box_center,
            f.box_rotation,
            f.box_half,
            self._inside,
            float(i.fx),
            float(i.fy),
            float(i.cx),
            float(i.cy),
            self._xs,
            self._ys,
            self.min_depth,
            self.max_depth,
            self._reach,
            self.instance,
            self._t,
            self._geom,
            depth,
            ids,
        )
        return depth, ids


@functools.cache
def _kernel():
    import numba

    @numba.njit(cache=True, nogil=True)
    def cast(
        rotation, origin, center, axis1, axis2, normal, half1, half2, geom_of, solid,
        box_center, box_rotation, box_half, inside, fx, fy, cx, cy, xs, ys, min_depth,
        max_depth, reach, instance, t_best, geom, depth, ids,
    ):  # fmt: skip
        width, height = xs.shape[0], ys.shape[0]
        t_best[:] = np.inf
        geom[:] = -1
        for b in range(box_half.shape[0]):  # is the camera inside box b?
            inside[b] = True
            for k in range(3):
                local = 0.0
                for m in range(3):
                    local += box_rotation[b, m, k] * (origin[m] - box_center[b, m])
                if abs(local) > box_half[b, k]:
                    inside[b] = False
        corner = np.empty((4, 3))  # face corners in the camera frame
        poly = np.empty((8, 3))  # the face clipped to z >= _NEAR
        p, a, bb, n = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
        for f in range(center.shape[0]):
            facing = 0.0
            for m in range(3):
                facing += normal[f, m] * (origin[m] - center[f, m])
            s = solid[f]
            if facing <= 0.0 and (s < 0 or not inside[s]):
                continue
            # cheap bounds first: the face lies within `radius` of its centre, so its z-depths
            # are within `radius` of the centre's, and a hit in range is at most `reach` away
            h1, h2 = half1[f], half2[f]
            radius = np.sqrt(h1 * h1 + h2 * h2)
            ahead, distance2 = 0.0, 0.0
            for m in range(3):
                d = center[f, m] - origin[m]
                ahead += d * rotation[m, 2]
                distance2 += d * d
            if ahead + radius < 0.0 or ahead - radius > max_depth:
                continue
            if distance2 > (reach + radius) * (reach + radius):
                continue
            # the face in the camera frame: centre p, axes a, bb, normal n
            for k in range(3):
                p[k] = a[k] = bb[k] = n[k] = 0.0
                for m in range(3):
                    p[k] += rotation[m, k] * (center[f, m] - origin[m])
                    a[k] += rotation[m, k] * axis1[f, m]
                    bb[k] += rotation[m, k] * axis2[f, m]
                    n[k] += rotation[m, k] * normal[f, m]
            zmin = np.inf
            for c in range(4):
                s1 = h1 if c == 0 or c == 1 else -h1
                s2 = h2 if c == 0 or c == 3 else -h2
                for k in range(3):
                    corner[c, k] = p[k] + s1 * a[k] + s2 * bb[k]
                zmin = min(zmin, corner[c, 2])
            if zmin > max_depth:  # every hit on the face would read out of range
                continue
            count = 0  # clip the quad to z >= _NEAR (Sutherland-Hodgman, one plane)
            for c in range(4):
                nxt = (c + 1) % 4
                z0, z1 = corner[c, 2], corner[nxt, 2]
                if z0 >= _NEAR:
                    poly[count, :] = corner[c, :]
                    count += 1
                if (z0 >= _NEAR) != (z1 >= _NEAR):
                    w = (_NEAR - z0) / (z1 - z0)
                    for k in range(3):
                        poly[count, k] = corner[c, k] + w * (corner[nxt, k] - corner[c, k])
                    poly[count, 2] = _NEAR
                    count += 1
            if count == 0:
                continue
            umin, umax, vmin, vmax = np.inf, -np.inf, np.inf, -np.inf
            for c in range(count):
                u = cx + fx * poly[c, 0] / poly[c, 2]
                v = cy + fy * poly[c, 1] / poly[c, 2]
                umin, umax = min(umin, u), max(umax, u)
                vmin, vmax = min(vmin, v), max(vmax, v)
            col0 = max(0, int(np.floor(max(umin, -2.0))) - 1)
            col1 = min(width - 1, int(np.ceil(min(umax, width + 1.0))) + 1)
            row0 = max(0, int(np.floor(max(vmin, -2.0))) - 1)
            row1 = min(height - 1, int(np.ceil(min(vmax, height + 1.0))) + 1)
            # per pixel (x, y, 1): t = offset / (n . ray); the hit's face coordinates are
            # t (a . ray) - a . p and t (bb . ray) - bb . p, each linear in x along a row
            offset = n[0] * p[0] + n[1] * p[1] + n[2] * p[2]
            pa = a[0] * p[0] + a[1] * p[1] + a[2] * p[2]
            pb = bb[0] * p[0] + bb[1] * p[1] + bb[2] * p[2]
            g = geom_of[f]
            for row in range(row0, row1 + 1):
                y = ys[row]
                kn, ka, kb = n[1] * y + n[2], a[1] * y + a[2], bb[1] * y + bb[2]
                base = row * width
                for col in range(col0, col1 + 1):
                    x = xs[col]
                    denominator = n[0] * x + kn
                    if denominator == 0.0:
                        continue
                    t = offset / denominator
                    if t < 0.0 or t >= t_best[base + col]:
                        continue
                    if abs(t * (a[0] * x + ka) - pa) > h1:
                        continue
                    if abs(t * (bb[0] * x + kb) - pb) > h2:
                        continue
                    t_best[base + col] = t
                    geom[base + col] = g
        for i in range(t_best.shape[0]):
            t = t_best[i]
            if geom[i] >= 0 and min_depth <= t <= max_depth:
                depth[i] = t
                ids[i] = instance[geom[i]]
            else:
                depth[i] = np.nan
                ids[i] = 0

    return cast
