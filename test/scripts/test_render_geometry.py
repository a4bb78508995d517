"""Test 2: the rendered image is geometrically right, lens distortion included.

A checkerboard texture on a plane at a known pose is rendered with EuRoC cam0; its inner corners,
found by cv2.findChessboardCorners + cornerSubPix, must lie within 0.3 px of the projections of
the known 3D corners through the camera model (pinhole + radial-tangential)."""
import cv2
import numpy as np
import pytest

from mono_msckf_tools.camera import CameraModel
from mono_msckf_tools.render import Renderer
from mono_msckf_tools.rotations import quat_exp, quat_to_rot
from mono_msckf_tools.scene import Scene
from mono_msckf_tools.textures import TextureAtlas

TILE = 1024
TEXEL_M = 0.001
SQUARE = 48          # texels per square
COLS, ROWS = 12, 9   # squares -> 11 x 8 inner corners
B0C, B0R = 224, 296  # board origin in the tile (texels)
PLATE_X = 1.0        # board plane x = PLATE_X (its min face looks at the camera)
Z_TOP = 2.012        # world z of tile row 0


def checker_tile():
    t = np.full((TILE, TILE), 235, np.uint8)
    for r in range(ROWS):
        for c in range(COLS):
            if (r + c) % 2 == 0:
                y0, x0 = B0R + r * SQUARE, B0C + c * SQUARE
                t[y0:y0 + SQUARE, x0:x0 + SQUARE] = 25
    return t


def board_corners_world():
    """Inner corners: texel boundaries -> world (face x = PLATE_X, u = y, v = -z)."""
    pts = []
    for r in range(1, ROWS):
        for c in range(1, COLS):
            col = B0C + c * SQUARE
            row = B0R + r * SQUARE
            y = (col - 512) * TEXEL_M        # cu = y / texel + 512
            z = Z_TOP - row * TEXEL_M        # cv = -z / texel + Z_TOP / texel
            pts.append([PLATE_X, y, z])
    return np.array(pts)


def make_scene():
    rng = np.random.default_rng(0)
    plate = (np.array([PLATE_X, -0.5, 1.0]), np.array([PLATE_X + 0.02, 0.5, 2.0]))
    sc = Scene([-3, -3, 0], [3, 3, 3], [plate], n_textures=2, rng=rng, texel_m=0.01, kind="test")
    sc.tex_id[:] = 1  # plain grey elsewhere
    sc.gain[:] = 1.0
    face = 6 + 0  # box 0, axis x, min side
    sc.set_material(face, tex_id=0, texel_m=TEXEL_M, off_u=512.0, off_v=Z_TOP / TEXEL_M, gain=1.0)
    atlas = TextureAtlas([checker_tile(), np.full((TILE, TILE), 128, np.uint8)])
    return sc, atlas


def camera_pose(yaw_deg, pitch_deg, roll_deg, pos):
    # camera looking along +x: camera x = -y_w, camera y = -z_w, camera z = +x_w
    R0 = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    Rz = quat_to_rot(quat_exp(np.array([0, 0, np.radians(yaw_deg)])))
    Rc = quat_to_rot(quat_exp(np.array([np.radians(pitch_deg), 0, 0])))
    Rr = quat_to_rot(quat_exp(np.array([0, 0, np.radians(roll_deg)])))
    return Rz @ R0 @ Rc @ Rr, np.array(pos, float)


@pytest.mark.parametrize("pose", [(6, -4, 5, [0.45, 0.03, 1.5]), (-12, 8, -10, [0.40, -0.05, 1.55])],
                         ids=["pose_a", "pose_b"])
def test_checkerboard_corners_match_projection(pose):
    cam = CameraModel.euroc_cam0()
    sc, atlas = make_scene()
    r = Renderer(cam, sc, atlas, image_noise=0.0, vignette=0.0)
    R_wc, p_wc = camera_pose(*pose)
    img = r.render(R_wc, p_wc)
    pattern = (COLS - 1, ROWS - 1)
    ok, corners = cv2.findChessboardCorners(img, pattern, flags=cv2.CALIB_CB_ADAPTIVE_THRESH)
    assert ok, "checkerboard not found in the rendered image"
    corners = cv2.cornerSubPix(img, corners, (5, 5), (-1, -1),
                               (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 100, 1e-4))[:, 0]
    pw = board_corners_world()
    pc = (pw - p_wc) @ R_wc  # world -> camera
    proj = cam.project(pc)
    d = np.linalg.norm(corners[:, None, :] - proj[None, :, :], axis=2)
    err = d.min(axis=1)
    assert len(set(d.argmin(axis=1))) == len(proj), "each corner matches a different projection"
    # the board must reach the distorted image periphery for the test to mean something
    r_px = np.hypot(proj[:, 0] - cam.cx, proj[:, 1] - cam.cy).max()
    pinhole = np.stack([cam.fx * pc[:, 0] / pc[:, 2] + cam.cx, cam.fy * pc[:, 1] / pc[:, 2] + cam.cy], 1)
    dist_px = np.linalg.norm(pinhole - proj, axis=1).max()
    print(f"\n[render geometry] {pose[:3]}: {len(err)} corners, error mean "
          f"{err.mean():.3f} px, max {err.max():.3f} px (corners up to {r_px:.0f} px from the "
          f"centre, distortion up to {dist_px:.1f} px)")
    assert dist_px > 10.0
    assert err.max() < 0.3
