"""Ray-casting renderer: per output pixel, the precomputed undistorted ray (so the image has the
camera's lens distortion), intersected with the room and the boxes (boxes only over their projected
window), then a trilinear mip-mapped texture lookup in the atlas, gain, vignette and image noise.
The per-pixel work is the C++ kernel src/sim/render_kernel.cpp, built by the package build
(libmono_msckf_render_kernel.so) and called through ctypes; this module prepares its inputs.
"""
import ctypes
import os

import numpy as np

_KERNEL = None
ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
KERNEL_NAME = "libmono_msckf_render_kernel.so"


def cache_dir():
    """Where the simulator caches what it derives (texture atlases)."""
    return os.environ.get("MONO_MSCKF_SIM_BUILD", os.path.join(ROOT, "build", "sim"))


def kernel_path():
    """The built kernel: $MONO_MSCKF_RENDER_KERNEL, else the workspace's devel/lib."""
    if os.environ.get("MONO_MSCKF_RENDER_KERNEL"):
        return os.environ["MONO_MSCKF_RENDER_KERNEL"]
    ws = os.environ.get("MONO_MSCKF_WS", os.path.join(os.environ.get("MONO_MSCKF_BUILD", os.path.join(ROOT, "build")), ".ws"))
    return os.path.join(ws, "devel", "lib", KERNEL_NAME)


def load_kernel():
    """ctypes handle of the kernel; RuntimeError naming the file and the fix when it is not built."""
    global _KERNEL
    if _KERNEL is not None:
        return _KERNEL
    path = kernel_path()
    try:
        lib = ctypes.CDLL(path)
    except OSError as e:
        raise RuntimeError(f"render kernel {path} cannot be loaded ({e}); build the package first "
                           "(scripts/build.sh), or point MONO_MSCKF_RENDER_KERNEL at the library") from None
    fp = ctypes.POINTER(ctypes.c_float)
    dp = ctypes.POINTER(ctypes.c_double)
    ip = ctypes.POINTER(ctypes.c_int)
    lib.mono_msckf_render.restype = ctypes.c_int
    lib.mono_msckf_render.argtypes = (
        [ctypes.c_int, ctypes.c_int, fp, fp, fp, fp, dp, dp, dp, dp, ctypes.c_int, dp, dp, ip, ip,
         fp, fp, fp, fp, ctypes.POINTER(ctypes.c_uint8), ctypes.c_int, ctypes.c_int, fp, fp,
         ctypes.c_int, ctypes.c_int, ctypes.c_float, ctypes.c_float, ctypes.c_float,
         ctypes.c_uint64, fp, ctypes.POINTER(ctypes.c_int16), ctypes.POINTER(ctypes.c_uint8)])
    _KERNEL = lib
    return lib


def _ptr(a, ctype):
    return a.ctypes.data_as(ctypes.POINTER(ctype))


class Renderer:
    def __init__(self, camera, scene, atlas, image_noise=1.5, vignette=0.25, lod_bias=0.0):
        self.camera, self.scene, self.atlas = camera, scene, atlas
        rm, self.ray_residual_px = camera.ray_map()
        h, w = rm.shape[:2]
        self.shape = (h, w)
        self.rays = np.concatenate([rm, np.ones((h, w, 1))], axis=2)
        norm = np.linalg.norm(self.rays, axis=2)
        unit = self.rays / norm[..., None]
        # angular size of each pixel, from the angle to its neighbours
        ax = np.arccos(np.clip(np.sum(unit[:, 1:] * unit[:, :-1], 2), -1, 1))
        ay = np.arccos(np.clip(np.sum(unit[1:] * unit[:-1], 2), -1, 1))
        ax = np.concatenate([ax, ax[:, -1:]], 1)
        ay = np.concatenate([ay, ay[-1:]], 0)
        self.ray_norm = norm.astype(np.float32)
        self.alpha = np.sqrt(ax * ay).astype(np.float32)
        self.rays = self.rays.astype(np.float32)
        self.col_min_x, self.col_max_x = rm[..., 0].min(0), rm[..., 0].max(0)
        self.row_min_y, self.row_max_y = rm[..., 1].min(1), rm[..., 1].max(1)
        yy, xx = np.mgrid[0:h, 0:w]
        r2 = ((xx - camera.cx) / w) ** 2 + ((yy - camera.cy) / h) ** 2
        self.vignette = (1.0 - vignette * np.clip(r2 / 0.5, 0, 1.5)).astype(np.float32)
        self.image_noise = float(image_noise)
        self.lod_bias = float(lod_bias)
        sc = scene
        self.box_corners = [np.array([[x, y, z] for x in (a[0], b[0]) for y in (a[1], b[1])
                                      for z in (a[2], b[2])]) for a, b in sc.boxes]
        self.lib = load_kernel()
        self._kernel_inputs()

    def _window(self, corners_c):
        """(r0, r1, c0, c1) pixel window that contains the box, None if not visible."""
        z = corners_c[:, 2]
        h, w = self.shape
        if z.max() <= 1e-3:
            return None
        if z.min() <= 0.05:
            return 0, h, 0, w
        x = corners_c[:, 0] / z
        y = corners_c[:, 1] / z
        cols = np.nonzero((self.col_max_x >= x.min()) & (self.col_min_x <= x.max()))[0]
        rows = np.nonzero((self.row_max_y >= y.min()) & (self.row_min_y <= y.max()))[0]
        if cols.size == 0 or rows.size == 0:
            return None
        return rows[0], rows[-1] + 1, cols[0], cols[-1] + 1

    def _kernel_inputs(self):
        sc, at = self.scene, self.atlas
        self._c = dict(
            rays=np.ascontiguousarray(self.rays, np.float32),
            inv_ray_norm=np.ascontiguousarray(1.0 / self.ray_norm, np.float32),
            foot_scale=np.ascontiguousarray(self.ray_norm * self.alpha, np.float32),
            vignette=np.ascontiguousarray(self.vignette, np.float32),
            room_min=np.ascontiguousarray(sc.room_min, np.float64),
            room_max=np.ascontiguousarray(sc.room_max, np.float64),
            box_min=np.ascontiguousarray([b[0] for b in sc.boxes] or np.zeros((0, 3)), np.float64),
            box_max=np.ascontiguousarray([b[1] for b in sc.boxes] or np.zeros((0, 3)), np.float64),
            tex_id=np.ascontiguousarray(sc.tex_id, np.int32),
            inv_texel=np.ascontiguousarray(sc.inv_texel, np.float32),
            off_u=np.ascontiguousarray(sc.off_u, np.float32),
            off_v=np.ascontiguousarray(sc.off_v, np.float32),
            gain=np.ascontiguousarray(sc.gain, np.float32),
            atlas=np.ascontiguousarray(at.atlas, np.uint8),
            tile_x=np.ascontiguousarray(at.tile_x, np.float32),
            tile_y=np.ascontiguousarray(at.tile_y, np.float32))

    def render(self, R_wc, p_wc, rng=None, gain=1.0, noise_seed=None, want_geometry=False):
        """uint8 image of the camera at pose (R_wc, p_wc); with want_geometry also the per-pixel hit
        distance (along the unnormalised ray) and surface id. The noise is deterministic per
        noise_seed (drawn from rng when not given; none without either)."""
        c = self._c
        h, w = self.shape
        R = np.ascontiguousarray(R_wc, np.float64)
        o = np.ascontiguousarray(p_wc, np.float64)
        rects = np.zeros((len(self.box_corners), 4), np.int32)
        for b, corners in enumerate(self.box_corners):
            win = self._window((corners - o) @ R)
            rects[b] = win if win is not None else (0, 0, 0, 0)
        if noise_seed is None:
            noise_seed = int(rng.integers(0, 2 ** 63)) if rng is not None else 0
        sigma = self.image_noise if (rng is not None or noise_seed) else 0.0
        out = np.empty((h, w), np.uint8)
        t_out = np.empty((h, w), np.float32) if want_geometry else None
        sid_out = np.empty((h, w), np.int16) if want_geometry else None
        at = self.atlas
        self.lib.mono_msckf_render(
            h, w, _ptr(c["rays"], ctypes.c_float), _ptr(c["inv_ray_norm"], ctypes.c_float),
            _ptr(c["foot_scale"], ctypes.c_float), _ptr(c["vignette"], ctypes.c_float),
            _ptr(R, ctypes.c_double), _ptr(o, ctypes.c_double), _ptr(c["room_min"], ctypes.c_double),
            _ptr(c["room_max"], ctypes.c_double), len(self.box_corners),
            _ptr(c["box_min"], ctypes.c_double), _ptr(c["box_max"], ctypes.c_double),
            _ptr(rects, ctypes.c_int), _ptr(c["tex_id"], ctypes.c_int),
            _ptr(c["inv_texel"], ctypes.c_float), _ptr(c["off_u"], ctypes.c_float),
            _ptr(c["off_v"], ctypes.c_float), _ptr(c["gain"], ctypes.c_float),
            _ptr(c["atlas"], ctypes.c_uint8), c["atlas"].shape[1], at.n_levels,
            _ptr(c["tile_x"], ctypes.c_float), _ptr(c["tile_y"], ctypes.c_float),
            at.tile_x.shape[1], at.size, self.lod_bias, float(gain), float(sigma),
            ctypes.c_uint64(noise_seed & (2 ** 64 - 1)),
            _ptr(t_out, ctypes.c_float) if want_geometry else None,
            _ptr(sid_out, ctypes.c_int16) if want_geometry else None,
            _ptr(out, ctypes.c_uint8))
        if want_geometry:
            return out, t_out, sid_out
        return out
