"""Ray-casting renderer: per output pixel, the precomputed undistorted ray (so the image has the
camera's lens distortion), intersected with the room and the boxes (numpy, float32; boxes only
over their projected window), then a trilinear mip-mapped texture lookup (cv2.remap in the atlas).
"""
import ctypes
import hashlib
import os
import shutil
import subprocess
import sys

import cv2
import numpy as np

from .scene import ROOM_FACES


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
        self.box_arr = [(a.astype(np.float32), b.astype(np.float32)) for a, b in sc.boxes]
        self.box_corners = [np.array([[x, y, z] for x in (a[0], b[0]) for y in (a[1], b[1])
                                      for z in (a[2], b[2])]) for a, b in sc.boxes]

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

    def geometry(self, R_wc, p_wc):
        """Per-pixel hit distance t (along the unnormalised ray) and surface id."""
        R = np.asarray(R_wc, np.float32)
        o = np.asarray(p_wc, np.float64)
        d = self.rays @ R.T  # (h, w, 3) world directions
        dx, dy, dz = d[..., 0], d[..., 1], d[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = [1.0 / dx, 1.0 / dy, 1.0 / dz]
        sc = self.scene
        # room: the camera is inside, the exit face is the hit
        t = None
        sid = None
        for a, (da, ia) in enumerate(zip((dx, dy, dz), inv)):
            pos = da > 0
            ta = np.where(pos, np.float32(sc.room_max[a] - o[a]), np.float32(sc.room_min[a] - o[a])) * ia
            fa = np.where(pos, np.int16(2 * a + 1), np.int16(2 * a))
            if t is None:
                t, sid = ta, fa
            else:
                m = ta < t
                t = np.where(m, ta, t)
                sid = np.where(m, fa, sid)
        o32 = o.astype(np.float32)
        for b, ((bmin, bmax), corners) in enumerate(zip(self.box_arr, self.box_corners)):
            win = self._window((corners - o) @ R.astype(np.float64))
            if win is None:
                continue
            r0, r1, c0, c1 = win
            tn = tf = axis_n = None
            dsub = []
            for a in range(3):
                ia = inv[a][r0:r1, c0:c1]
                t1 = (bmin[a] - o32[a]) * ia
                t2 = (bmax[a] - o32[a]) * ia
                near = np.minimum(t1, t2)
                far = np.maximum(t1, t2)
                dsub.append(d[r0:r1, c0:c1, a])
                if tn is None:
                    tn, tf, axis_n = near, far, np.zeros(near.shape, np.int16)
                else:
                    m = near > tn
                    tn = np.where(m, near, tn)
                    axis_n = np.where(m, np.int16(a), axis_n)
                    tf = np.minimum(tf, far)
            tw = t[r0:r1, c0:c1]
            hit = (tn <= tf) & (tn > 0) & (tn < tw)
            if not hit.any():
                continue
            dn = np.choose(axis_n, dsub)
            face = (ROOM_FACES * (b + 1) + 2 * axis_n + (dn < 0)).astype(np.int16)
            tw[hit] = tn[hit]
            sw = sid[r0:r1, c0:c1]
            sw[hit] = face[hit]
        return t, sid, d

    def render(self, R_wc, p_wc, rng=None, gain=1.0):
        """uint8 image of the camera at pose (R_wc, p_wc)."""
        t, sid, d = self.geometry(R_wc, p_wc)
        sc, at = self.scene, self.atlas
        o = np.asarray(p_wc, np.float32)
        axis = (sid % 6) // 2
        X = o[0] + t * d[..., 0]
        Y = o[1] + t * d[..., 1]
        Z = o[2] + t * d[..., 2]
        # in-plane coordinates: x-walls (y, -z), y-walls (x, -z), floor/ceiling (x, y)
        u = np.where(axis == 0, Y, X)
        v = np.where(axis == 2, Y, -Z)
        inv_texel = sc.inv_texel[sid]
        cu = u * inv_texel + sc.off_u[sid]
        cv = v * inv_texel + sc.off_v[sid]
        dn = np.abs(np.choose(axis, (d[..., 0], d[..., 1], d[..., 2])))
        cos = dn / self.ray_norm
        footprint = t * self.ray_norm * self.alpha / np.sqrt(np.maximum(cos, 0.03))
        lod = np.log2(np.maximum(footprint * inv_texel, 1e-6)) + self.lod_bias
        nl = at.n_levels
        l0 = np.clip(np.floor(lod), 0, nl - 2).astype(np.int32)
        frac = np.clip(lod - l0, 0.0, 1.0).astype(np.float32)
        tex = sc.tex_id[sid]
        out = None
        for k in (0, 1):
            lv = l0 + k
            s = at.level_scale[lv]
            size = at.level_size[lv]
            mx = at.tile_x[lv, tex] + np.mod(cu * s, size) - 0.5
            my = at.tile_y[lv, tex] + np.mod(cv * s, size) - 0.5
            val = cv2.remap(at.atlas, mx, my, cv2.INTER_LINEAR).astype(np.float32)
            out = val if out is None else out + frac * (val - out)
        img = out * (sc.gain[sid] * self.vignette * np.float32(gain))
        if rng is not None and self.image_noise > 0:
            img += rng.standard_normal(img.shape, dtype=np.float32) * np.float32(self.image_noise)
        return np.clip(img + 0.5, 0, 255).astype(np.uint8)


# ---------------------------------------------------------------------------------------------
# C++ kernel (same algorithm, one fused loop): about 4x faster than the numpy path above.

_KERNEL = None


def _kernel_build_dir():
    root = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
    return os.environ.get("MONO_MSCKF_SIM_BUILD", os.path.join(root, "build", "sim"))


def load_kernel(verbose=False):
    """ctypes handle of the compiled kernel (built with g++ on first use), None if impossible."""
    global _KERNEL
    if _KERNEL is not None:
        return _KERNEL or None
    src = os.path.join(os.path.dirname(os.path.abspath(__file__)), "render_kernel.cpp")
    with open(src, "rb") as f:
        h = hashlib.sha1(f.read())
    # -march=native code is CPU specific: the CPU's feature flags are part of the cache key
    try:
        with open("/proc/cpuinfo") as f:
            h.update(next((ln for ln in f if ln.startswith("flags")), "").encode())
    except OSError:
        pass
    tag = h.hexdigest()[:12]
    out_dir = _kernel_build_dir()
    lib_path = os.path.join(out_dir, f"render_kernel_{tag}.so")
    try:
        if not os.path.exists(lib_path):
            os.makedirs(out_dir, exist_ok=True)
            cxx = shutil.which("g++") or shutil.which("c++")
            if cxx is None:
                raise OSError("no C++ compiler (g++) found")
            tmp = f"{lib_path}.{os.getpid()}.tmp"
            base = [cxx, "-O3", "-fno-math-errno", "-fPIC", "-shared", "-std=c++11", "-o", tmp, src]
            # best first: this CPU's instruction set and OpenMP; then plainer builds
            for extra in (["-march=native", "-fopenmp"], ["-fopenmp"], []):
                r = subprocess.run(base[:1] + extra + base[1:], capture_output=True, text=True)
                if r.returncode == 0:
                    break
            else:
                raise subprocess.CalledProcessError(r.returncode, base, r.stdout, r.stderr)
            os.replace(tmp, lib_path)  # atomic: parallel runs never load a half-written file
        lib = ctypes.CDLL(lib_path)
    except (OSError, subprocess.CalledProcessError) as e:
        msg = getattr(e, "stderr", None) or str(e)
        print(f"[simulate] C++ render kernel unavailable ({msg.strip()[:200]}); using numpy",
              file=sys.stderr)
        _KERNEL = False
        return None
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


class FastRenderer(Renderer):
    """Renderer running the C++ kernel; falls back to the numpy path if it cannot be built."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.lib = load_kernel()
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

    @property
    def uses_kernel(self):
        return self.lib is not None

    def render(self, R_wc, p_wc, rng=None, gain=1.0, noise_seed=None, want_geometry=False):
        if self.lib is None:
            return super().render(R_wc, p_wc, rng=rng, gain=gain)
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
