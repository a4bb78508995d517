"""The simulated world: a room (or hall) of axis-aligned walls around the trajectory, with boxes,
pillars and wall-mounted blocks at several depths. Each surface (6 room faces, then 6 faces per
box) has a material: texture tile, texel size, texture offset and brightness gain."""
import numpy as np

ROOM_FACES = 6
AXIS_NAMES = "xyz"


class Scene:
    def __init__(self, room_min, room_max, boxes, n_textures, rng, texel_m, kind):
        self.room_min = np.asarray(room_min, float)
        self.room_max = np.asarray(room_max, float)
        self.boxes = [(np.asarray(a, float), np.asarray(b, float)) for a, b in boxes]
        self.kind = kind
        n = ROOM_FACES * (1 + len(self.boxes))
        self.n_surfaces = n
        self.tex_id = rng.integers(0, n_textures, n).astype(np.int32)
        # boxes get finer texels than walls: they are the close-up surfaces
        texel = np.full(n, texel_m, np.float64)
        texel[ROOM_FACES:] = texel_m * rng.uniform(0.55, 0.9, n - ROOM_FACES)
        texel[:ROOM_FACES] *= rng.uniform(0.9, 1.3, ROOM_FACES)
        if kind == "hall":
            texel[4] *= 0.4  # the floor is seen from ~0.5 m at take-off: keep it sharp there
        self.inv_texel = (1.0 / texel).astype(np.float32)
        self.off_u = rng.uniform(0, 4096, n).astype(np.float32)
        self.off_v = rng.uniform(0, 4096, n).astype(np.float32)
        self.gain = rng.uniform(0.65, 1.15, n).astype(np.float32)

    def set_material(self, surface, tex_id, texel_m, off_u=0.0, off_v=0.0, gain=1.0):
        self.tex_id[surface] = tex_id
        self.inv_texel[surface] = 1.0 / texel_m
        self.off_u[surface] = off_u
        self.off_v[surface] = off_v
        self.gain[surface] = gain

    def describe(self):
        size = self.room_max - self.room_min
        return (f"{self.kind} {size[0]:.1f} x {size[1]:.1f} x {size[2]:.1f} m with "
                f"{len(self.boxes)} boxes/pillars")


def _box_distance(points, bmin, bmax):
    d = np.maximum(np.maximum(bmin - points, points - bmax), 0.0)
    return np.linalg.norm(d, axis=1)


def build_scene(positions, rng, n_textures, clearance_m=0.7, texel_scale=1.0):
    """Scene containing the trajectory `positions` (N,3) with margin; objects keep
    `clearance_m` from every trajectory point."""
    pmin, pmax = positions.min(0), positions.max(0)
    center = 0.5 * (pmin + pmax)
    ext = pmax - pmin
    hall = max(ext[0], ext[1]) > 8.0 or ext[2] > 3.0
    if hall:
        half = np.maximum([15.0, 10.0], 0.5 * ext[:2] + 3.0)
        height = max(10.0, pmax[2] + 3.0)
        texel, n_obj, kind = 0.005 * texel_scale, 40, "hall"
    else:
        half = np.maximum([4.0, 4.0], 0.5 * ext[:2] + 1.8)
        height = max(4.0, pmax[2] + 1.2)
        texel, n_obj, kind = 0.002 * texel_scale, 24, "room"
    floor = min(0.0, pmin[2] - 0.6)
    room_min = np.array([center[0] - half[0], center[1] - half[1], floor])
    room_max = np.array([center[0] + half[0], center[1] + half[1], floor + height])
    # subsample the path for the clearance test
    pts = positions[:: max(1, len(positions) // 4000)]
    boxes = []
    tries = 0
    while len(boxes) < n_obj and tries < 4000:
        tries += 1
        kind_r = rng.random()
        s = 1.0 if not hall else 2.5
        if kind_r < 0.3:  # pillar floor to ceiling
            w = rng.uniform(0.25, 0.6) * s
            size = np.array([w, w * rng.uniform(0.7, 1.4), height])
        elif kind_r < 0.75:  # box on the floor
            size = np.array([rng.uniform(0.3, 1.3), rng.uniform(0.3, 1.3), rng.uniform(0.3, 1.8)]) * s
        else:  # block on a wall, at some height
            size = np.array([rng.uniform(0.2, 0.6), rng.uniform(0.5, 1.5), rng.uniform(0.3, 1.0)]) * s
        lo = room_min + 0.02
        hi = room_max - size - 0.02
        if np.any(hi <= lo):
            continue
        corner = rng.uniform(lo, hi)
        if kind_r < 0.75:
            corner[2] = room_min[2]
        else:  # stick it to a random wall
            axis = int(rng.integers(0, 2))
            if rng.random() < 0.5:
                corner[axis] = room_min[axis]
            else:
                corner[axis] = room_max[axis] - size[axis] if axis == 0 else room_max[axis] - size[axis]
            if axis == 1:
                size[[0, 1]] = size[[1, 0]]
                corner = np.minimum(corner, room_max - size)
                corner[1] = room_min[1] if corner[1] < center[1] else room_max[1] - size[1]
        bmin, bmax = corner, corner + size
        bmax = np.minimum(bmax, room_max)
        if _box_distance(pts, bmin, bmax).min() < clearance_m:
            continue
        boxes.append((bmin, bmax))
    return Scene(room_min, room_max, boxes, n_textures, rng, texel, kind)
