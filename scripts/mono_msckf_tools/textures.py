"""Texture tiles with natural image statistics, and their mip-mapped atlas.

Tiles are square, periodic in use (the renderer wraps texture coordinates) and of three kinds:
mosaics of real EuRoC frames (mirrored, rescaled crops), 'dead leaves' (occluding random discs
and rectangles with power-law sizes: 1/f spectrum and sharp corners, like man-made scenes), and
mixtures with 1/f noise. Every tile is normalised to a real-image mean and contrast.
The atlas holds every level of every tile with a wrapped border, so one cv2.remap per level pair
does trilinear (mip-mapped) filtering of the whole frame: no aliasing flicker at a distance,
full detail up close.
"""
import glob
import os

import cv2
import numpy as np

DEFAULT_FRAMES_GLOB = "euroc/V1_01_easy_first5s/mav0/cam0/data/*.png"
PAD = 2  # wrapped border texels around each tile at each level (bilinear needs 1)
MIN_LEVEL_SIZE = 4


def shared_data_dir():
    here = os.path.dirname(os.path.abspath(__file__))
    return os.environ.get("MONO_MSCKF_SHARED_DATA_DIR",
                          os.path.normpath(os.path.join(here, "..", "..", "..", "shared", "data")))


def load_real_frames(max_frames=24):
    files = sorted(glob.glob(os.path.join(shared_data_dir(), DEFAULT_FRAMES_GLOB)))
    if not files:
        return []
    pick = files[:: max(1, len(files) // max_frames)][:max_frames]
    out = []
    for f in pick:
        img = cv2.imread(f, cv2.IMREAD_GRAYSCALE)
        if img is not None:
            out.append(img)
    return out


def pink_noise(rng, size, beta=1.0):
    """Periodic 1/f^beta noise, zero mean, unit std."""
    fx = np.fft.fftfreq(size)[:, None]
    fy = np.fft.fftfreq(size)[None, :]
    f = np.sqrt(fx * fx + fy * fy)
    f[0, 0] = 1.0
    spec = (rng.standard_normal((size, size)) + 1j * rng.standard_normal((size, size))) / f ** beta
    spec[0, 0] = 0
    img = np.real(np.fft.ifft2(spec))
    return (img - img.mean()) / (img.std() + 1e-12)


def dead_leaves(rng, size, n_shapes=14000, r_min=2.0, r_max=None):
    """Occluding shapes with radii ~ r^-3 (scale invariant), drawn back to front; n_shapes is
    for a 1024 tile and scales with the area."""
    r_max = r_max or size / 5
    n_shapes = int(n_shapes * (size / 1024.0) ** 2)
    img = np.full((size, size), float(rng.uniform(60, 200)), np.float32)
    u = rng.random(n_shapes)
    # inverse CDF of p(r) ~ r^-3 on [r_min, r_max]
    r = 1.0 / np.sqrt(1.0 / r_min ** 2 - u * (1.0 / r_min ** 2 - 1.0 / r_max ** 2))
    order = np.argsort(-r)  # big first, small on top
    for i in order:
        c = (int(rng.integers(0, size)), int(rng.integers(0, size)))
        g = float(rng.uniform(10, 245))
        ri = max(1, int(r[i]))
        kind = rng.random()
        if kind < 0.45:
            cv2.circle(img, c, ri, g, -1, cv2.LINE_AA)
        elif kind < 0.9:
            a = rng.uniform(0.3, 1.0)
            ang = rng.uniform(0, 180) if rng.random() < 0.3 else 0.0
            box = cv2.boxPoints(((c[0], c[1]), (2 * ri, 2 * ri * a), ang)).astype(np.int32)
            cv2.fillConvexPoly(img, box, g, cv2.LINE_AA)
        else:
            p2 = (c[0] + int(rng.integers(-3 * ri, 3 * ri + 1)), c[1] + int(rng.integers(-3 * ri, 3 * ri + 1)))
            cv2.line(img, c, p2, g, max(1, ri // 4), cv2.LINE_AA)
    return img


def photo_mosaic(rng, size, frames):
    """Grid of mirrored, rescaled crops of real camera frames."""
    img = np.zeros((size, size), np.float32)
    cells = int(rng.integers(2, 4))
    cell = size // cells
    for i in range(cells):
        for j in range(cells):
            f = frames[int(rng.integers(0, len(frames)))]
            s = rng.uniform(0.8, 2.2)
            h = min(int(cell / s), f.shape[0] - 40)
            w = min(int(cell / s), f.shape[1] - 40)
            y0 = int(rng.integers(20, f.shape[0] - h - 19))
            x0 = int(rng.integers(20, f.shape[1] - w - 19))
            crop = f[y0:y0 + h, x0:x0 + w].astype(np.float32)
            crop = cv2.resize(crop, (cell, cell), interpolation=cv2.INTER_CUBIC)
            if rng.random() < 0.5:
                crop = crop[:, ::-1]
            if rng.random() < 0.5:
                crop = crop[::-1, :]
            crop = (crop - crop.mean()) / (crop.std() + 1e-6)
            ye = size if i == cells - 1 else (i + 1) * cell
            xe = size if j == cells - 1 else (j + 1) * cell
            img[i * cell:ye, j * cell:xe] = cv2.resize(crop, (xe - j * cell, ye - i * cell))
    return img


def normalise(img, rng):
    img = (img - img.mean()) / (img.std() + 1e-6)
    mean = rng.uniform(100, 150)
    std = rng.uniform(40, 58)
    return np.clip(mean + std * img, 0, 255)


def make_tiles(rng, n_tiles=10, size=1024, frames=None):
    """n_tiles uint8 tiles of size x size, mixed kinds (real frames used if available)."""
    frames = load_real_frames() if frames is None else frames
    tiles = []
    for k in range(n_tiles):
        kind = k % 4 if frames else (1 + k % 3)
        fine = pink_noise(rng, size, 0.8)
        if kind == 0:
            base = photo_mosaic(rng, size, frames)
            img = base + 0.35 * fine
        elif kind == 1:
            base = dead_leaves(rng, size)
            img = (base - base.mean()) / (base.std() + 1e-6) + 0.25 * fine
        elif kind == 2:
            a = photo_mosaic(rng, size, frames) if frames else pink_noise(rng, size, 1.2)
            b = dead_leaves(rng, size, n_shapes=9000)
            b = (b - b.mean()) / (b.std() + 1e-6)
            img = 0.6 * a + 0.6 * b + 0.3 * fine
        else:
            base = pink_noise(rng, size, 1.15)
            leaves = dead_leaves(rng, size, n_shapes=5000, r_min=3.0)
            img = base + 0.5 * (leaves - leaves.mean()) / (leaves.std() + 1e-6) + 0.3 * fine
        tiles.append(normalise(img, rng).astype(np.uint8))
    return tiles


def cached_atlas(seed, n_tiles, size, cache_dir):
    """TextureAtlas of make_tiles(seed), stored in cache_dir (tiles take ~20 s to make at 2048)."""
    import hashlib
    with open(os.path.abspath(__file__), "rb") as f:
        code = hashlib.sha1(f.read()).hexdigest()[:10]
    frames = load_real_frames()
    path = os.path.join(cache_dir, f"atlas_s{seed}_n{n_tiles}_t{size}_{'r' if frames else 'n'}_{code}.npz")
    if os.path.exists(path):
        try:
            with np.load(path) as z:
                return TextureAtlas.from_arrays(z)
        except (OSError, ValueError, KeyError):
            pass  # unreadable cache: rebuild
    tiles = make_tiles(np.random.default_rng([seed, 2]), n_tiles=n_tiles, size=size, frames=frames)
    atlas = TextureAtlas(tiles)
    try:
        os.makedirs(cache_dir, exist_ok=True)
        tmp = f"{path}.{os.getpid()}.tmp.npz"
        np.savez(tmp, atlas=atlas.atlas, tile_x=atlas.tile_x, tile_y=atlas.tile_y,
                 size=atlas.size, n_levels=atlas.n_levels)
        os.replace(tmp, path)
    except OSError:
        pass  # no cache, fine
    return atlas


class TextureAtlas:
    """All mip levels of all tiles in one uint8 image, with lookup tables of tile origins."""

    @staticmethod
    def from_arrays(z):
        a = TextureAtlas.__new__(TextureAtlas)
        a.atlas, a.tile_x, a.tile_y = z["atlas"], z["tile_x"], z["tile_y"]
        a.size, a.n_levels = int(z["size"]), int(z["n_levels"])
        a.level_scale = (0.5 ** np.arange(a.n_levels)).astype(np.float32)
        a.level_size = (a.size * a.level_scale).astype(np.float32)
        return a

    def __init__(self, tiles):
        n = len(tiles)
        size = tiles[0].shape[0]
        self.size = size
        self.n_levels = int(np.log2(size // MIN_LEVEL_SIZE)) + 1
        self.cols = int(np.ceil(np.sqrt(n)))
        self.rows = int(np.ceil(n / self.cols))
        pyr = [[t.astype(np.float32) for t in tiles]]
        for _ in range(1, self.n_levels):
            pyr.append([cv2.resize(t, (t.shape[1] // 2, t.shape[0] // 2), interpolation=cv2.INTER_AREA)
                        for t in pyr[-1]])
        cell0 = size + 2 * PAD
        width = self.cols * cell0 + self.cols * (size // 2 + 2 * PAD)
        # levels >= 1 are stacked in a column to the right of level 0
        ys, y = [0], 0
        for level in range(1, self.n_levels):
            ys.append(y)
            y += self.rows * ((size >> level) + 2 * PAD)
        height = max(self.rows * cell0, y)
        atlas = np.zeros((height, width), np.uint8)
        self.tile_x = np.zeros((self.n_levels, n), np.float32)
        self.tile_y = np.zeros((self.n_levels, n), np.float32)
        for level in range(self.n_levels):
            ts = size >> level
            cell = ts + 2 * PAD
            x_base = 0 if level == 0 else self.cols * cell0
            y_base = 0 if level == 0 else ys[level]
            for k in range(n):
                r, c = divmod(k, self.cols)
                x0 = x_base + c * cell
                y0 = y_base + r * cell
                t = np.clip(np.rint(pyr[level][k]), 0, 255).astype(np.uint8)
                atlas[y0:y0 + cell, x0:x0 + cell] = np.pad(t, PAD, mode="wrap")
                self.tile_x[level, k] = x0 + PAD
                self.tile_y[level, k] = y0 + PAD
        self.atlas = atlas
        self.level_scale = (0.5 ** np.arange(self.n_levels)).astype(np.float32)
        self.level_size = (size * self.level_scale).astype(np.float32)
