"""The face scene renders off-screen for real: pictures that are not blank, a mouth that opens
where the mouth is and nowhere else, camera presets, in-place updates, skin normals."""

from __future__ import annotations

import numpy as np
import pytest

from animajaw.kinematics.pose import JawPose
from animajaw.render.meshes import vertex_normals
from animajaw.render.scene import CAMERAS, FaceScene, FrameInfo, overlay_text
from animajaw.render.skinstream import FaceModels, SkinStream

SIZE = (240, 200)
OPEN = JawPose(0.35, (0.0, 0.0, 0.0), (0.0, 0.0))


@pytest.fixture(scope="module")
def models():
    return FaceModels(1200)


@pytest.fixture(scope="module")
def states(models):
    stream = SkinStream(models, "open", "newton")
    rest = stream.rest()
    closed = stream.step(JawPose())
    opened = stream.step(OPEN)
    return rest, closed, opened


def _scene(models, rest, camera="front", **kw):
    return FaceScene(models.face, rest, "single", SIZE, camera, off_screen=True,
                     anti_aliasing="none", overlay=False, **kw)


def _pixel(scene, point_m, view=0):
    """(row, col) of a head-frame point in the image of subplot ``view``."""
    scene.plotter.subplot(0, view)
    ren = scene.plotter.renderer
    ren.SetWorldPoint(*point_m, 1.0)
    ren.WorldToDisplay()
    x, y, _ = ren.GetDisplayPoint()
    return int(round(scene.size[1] - 1 - y)), int(round(x))


def _crop(img, centre, half=(8, 12)):
    r, c = centre
    return img[max(0, r - half[0]): r + half[0], max(0, c - half[1]): c + half[1]].astype(float)


def _background(scene):
    """The same view with every actor hidden: the background alone."""
    actors = list(scene.plotter.renderer.actors.values())
    for a in actors:
        a.SetVisibility(False)
    img = scene.image()
    for a in actors:
        a.SetVisibility(True)
    return img


def test_the_face_is_drawn_lit_and_skin_coloured(models, states):
    rest, closed, _ = states
    scene = _scene(models, rest, "three-quarter")
    scene.update(closed, FrameInfo(0.0, "commanded"))
    img = scene.image()
    bg = _background(scene)
    scene.close()
    assert img.shape == (SIZE[1], SIZE[0], 3) and img.dtype == np.uint8
    face = np.abs(img.astype(int) - bg.astype(int)).max(axis=2) > 30
    # the head covers a good part of the picture, and it is shaded (lit), not one flat colour
    assert 0.15 < face.mean() < 0.9, face.mean()
    skin = img[face].astype(float)
    assert skin.std(axis=0).mean() > 8.0
    # skin tone: red above green above blue on average
    r, g, b = skin.mean(axis=0)
    assert r > g + 15 and g > b + 5, (r, g, b)


def test_mouth_region_changes_when_the_jaw_opens_and_the_forehead_does_not(models, states):
    rest, closed, opened = states
    scene = _scene(models, rest, "front")
    scene.update(closed, FrameInfo(0.0, "commanded"))
    img_closed = scene.image()
    scene.update(opened, FrameInfo(1.0, "commanded"))
    img_open = scene.image()
    mouth = _pixel(scene, models.face.mouth_centre_m + np.array([0.0, -0.006, 0.0]))
    forehead = _pixel(scene, (0.0, 0.085, 0.075))
    scene.close()
    mouth_diff = np.abs(_crop(img_open, mouth) - _crop(img_closed, mouth)).mean()
    forehead_diff = np.abs(_crop(img_open, forehead) - _crop(img_closed, forehead)).mean()
    # opening the jaw 20 degrees opens the mouth: a large change around it (mean over the crop
    # > 15 grey levels), the forehead stays within 1 level
    assert mouth_diff > 15.0, mouth_diff
    assert forehead_diff < 1.0, forehead_diff
    scene.close()
    # and the open mouth shows the upper incisors: around the edge of a central one, a 600x500
    # front view has near-white pixels when the mouth is open and none when it is closed
    big = FaceScene(models.face, rest, "single", (600, 500), "front", off_screen=True,
                    anti_aliasing="none", overlay=False)
    teeth = opened.bones_m["upper_teeth"]
    tip = teeth[(teeth[:, 0] > 0.0015) & (teeth[:, 0] < 0.0035)]  # the middle of a central incisor
    tip = tip[np.argsort(tip[:, 1])[: max(3, len(tip) // 20)]].mean(axis=0)  # its incisal edge
    low, high = _pixel(big, tip - np.array([0.0, 0.0005, 0.0])), _pixel(big, tip + np.array([0.0, 0.002, 0.0]))
    rows = slice(high[0], low[0] + 1)
    cols = slice(low[1] - 2, low[1] + 3)
    big.update(opened, FrameInfo(1.0, "commanded"))
    crop_open = big.image()[rows, cols].astype(float)
    big.update(closed, FrameInfo(0.0, "commanded"))
    crop_closed = big.image()[rows, cols].astype(float)
    big.close()
    assert _teeth_pixels(crop_open) >= 3, crop_open
    assert _teeth_pixels(crop_closed) == 0, crop_closed


def _teeth_pixels(crop) -> int:
    """Pixels bright and nearly grey (teeth), not the saturated reds of lips, tongue and skin."""
    return int(np.sum((crop.min(axis=2) > 150) & (np.ptp(crop, axis=2) < 45)))


def test_camera_presets_give_different_pictures(models, states):
    rest, closed, _ = states
    images = {}
    for cam in CAMERAS:
        scene = _scene(models, rest, cam)
        scene.update(closed, FrameInfo(0.0, "commanded"))
        images[cam] = scene.image().astype(float)
        scene.close()
    names = list(images)
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            assert np.abs(images[names[i]] - images[names[j]]).mean() > 5.0, (names[i], names[j])
    with pytest.raises(ValueError, match="camera"):
        _scene(models, rest, "top")


def test_updates_write_into_the_existing_actors(models, states):
    rest, closed, opened = states
    scene = _scene(models, rest, "front")
    ren = scene.plotter.renderer
    n_actors = ren.GetActors().GetNumberOfItems()
    points_obj = scene.views[0].skin.GetPoints()
    for k in range(4):
        scene.update(opened if k % 2 else closed, FrameInfo(k / 30.0, "commanded"))
        scene.render()
    assert ren.GetActors().GetNumberOfItems() == n_actors
    assert scene.views[0].skin.GetPoints() is points_obj
    # the drawn skin is the last state's skin, and the jaw bones moved with the pose
    np.testing.assert_array_equal(np.asarray(scene.views[0].skin.points), opened.skin_m)
    scene.update(closed, FrameInfo(0.0, "commanded"))
    np.testing.assert_array_equal(np.asarray(scene.views[0].skin.points), closed.skin_m)
    scene.update(opened, FrameInfo(0.0, "commanded"))
    np.testing.assert_allclose(np.asarray(scene.views[0].bones["lower_teeth"].points),
                               opened.bones_m["lower_teeth"])
    assert not np.allclose(opened.bones_m["lower_teeth"], closed.bones_m["lower_teeth"])
    scene.close()


def test_vertex_normals_of_a_sphere_point_outwards():
    pv = pytest.importorskip("pyvista")
    sphere = pv.Sphere(radius=0.1, theta_resolution=40, phi_resolution=30)
    pts = np.asarray(sphere.points)
    tri = np.asarray(sphere.faces).reshape(-1, 4)[:, 1:]
    n = vertex_normals(pts, tri)
    radial = pts / np.linalg.norm(pts, axis=1, keepdims=True)
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    assert np.min(np.abs(np.sum(n * radial, axis=1))) > 0.99


def test_overlay_shows_time_pose_loop_rate_and_faults(states):
    _, _, opened = states
    text = overlay_text(FrameInfo(1.25, "read-back", 99.5, "faults 2 (last: servo 3 stale)"), opened)
    assert "t =   1.25 s" in text
    assert f"hinge {np.degrees(0.35):5.1f} deg" in text
    assert "loop  99.5 Hz" in text and "servo 3 stale" in text
    pose = JawPose(0.0, (0.0012, -0.003, 0.0), (0.004, 0.0))
    from animajaw.render.skinstream import SkinState

    text = overlay_text(FrameInfo(0.0, "commanded"), SkinState(pose, opened.skin_m, {}, "open"))
    assert "x  +1.2" in text and "y  -3.0" in text and "throat up  +4.0" in text
    assert "loop" not in text  # unknown rate: no line
    assert "folded" not in text
    folded = overlay_text(FrameInfo(0.0, "commanded"), SkinState(pose, opened.skin_m, {}, "open", 7))
    assert "skin folded: 7 triangles turned over" in folded


@pytest.mark.parametrize("size,layout", [((800, 600), "single"), ((600, 800), "single"), ((1280, 480), "both")])
def test_every_camera_frames_the_whole_head(models, states, size, layout):
    """Whatever the window's shape (the live window is 800x600), every point of the skin falls
    inside the picture from every camera preset, and the head is not lost in it either: it
    spans most of the picture's height or width."""
    rest, closed, _ = states
    scene = FaceScene(models.face, rest, layout, size, "front", off_screen=True,
                      anti_aliasing="none", overlay=False)
    width = size[0] // (2 if layout == "both" else 1)
    for cam in CAMERAS:
        scene.set_camera(cam)
        rows, cols = [], []
        for p in closed.skin_m[::7]:
            r, c = _pixel(scene, p)
            rows.append(r)
            cols.append(c)
        rows, cols = np.array(rows), np.array(cols)
        assert rows.min() >= 0 and rows.max() < size[1] and cols.min() >= 0 and cols.max() < width, cam
        assert max(np.ptp(rows) / size[1], np.ptp(cols) / width) > 0.75, cam
    scene.close()


def test_frame_normals_equal_the_area_weighted_sum_of_triangle_normals():
    """VertexNormals (sparse incidence built once) against the plain scatter of every
    triangle's cross product onto its corners, on an irregular mesh whose triangles differ in
    size (area weighting matters), and again after the points moved."""
    from animajaw.render.meshes import VertexNormals

    rng = np.random.default_rng(3)
    pts = rng.normal(size=(60, 3))
    tri = np.array([rng.choice(60, 3, replace=False) for _ in range(150)])
    op = VertexNormals(tri, len(pts), sign=-1.0)
    for moved in (pts, pts + 0.3 * rng.normal(size=pts.shape)):
        e = moved[tri]
        tn = np.cross(e[:, 1] - e[:, 0], e[:, 2] - e[:, 0])
        want = np.zeros_like(moved)
        for c in range(3):
            np.add.at(want, tri[:, c], tn)
        used = np.linalg.norm(want, axis=1) > 0
        want[used] /= np.linalg.norm(want[used], axis=1, keepdims=True)
        got = op(moved)
        np.testing.assert_allclose(got[used], -want[used], atol=1e-12)
        assert np.all(got[~used] == 0)
    np.testing.assert_allclose(vertex_normals(pts, tri), -op(pts), atol=1e-12)


def test_solid_skin_culls_its_back_faces_and_the_picture_stays_the_same(models, states):
    """Solid, the skin's back faces are culled (the mouth's lining is in front of them wherever
    the inside shows): the open mouth looks the same as with them drawn, to a few pixels at
    folds; translucent, both sides are drawn."""
    rest, closed, opened = states
    scene = _scene(models, rest, "three-quarter")
    actor = scene.views[0].actor
    assert actor.prop.culling == "back"
    scene.update(opened, FrameInfo(0.0, "commanded"))
    culled = scene.image().astype(int)
    actor.prop.culling = "none"
    drawn = scene.image().astype(int)
    changed = np.abs(culled - drawn).max(axis=2) > 0
    assert changed.sum() <= 0.001 * changed.size
    scene.set_opacity(0.4)
    assert actor.prop.culling == "none"
    scene.set_opacity(1.0)
    assert actor.prop.culling == "back"
    scene.close()


def test_fxaa_is_fxaa_off_screen(models, states):
    """anti_aliasing fxaa smooths the outline off-screen too (EGL/OSMesa windows: pyvista
    would substitute SSAA, an earlier version none): FXAA is on, the picture differs from the
    unsmoothed one only along edges, and no multisampling or SSAA was turned on."""
    rest, closed, opened = states
    plain = _scene(models, rest, "three-quarter")
    smooth = FaceScene(models.face, rest, "single", SIZE, "three-quarter", off_screen=True,
                       anti_aliasing="fxaa", overlay=False)
    assert smooth.plotter.renderer.GetUseFXAA() and not plain.plotter.renderer.GetUseFXAA()
    assert smooth.plotter.ren_win.GetMultiSamples() == 0
    assert smooth.plotter.renderer.GetPass() is None or "SSAA" not in type(smooth.plotter.renderer.GetPass()).__name__
    a, b = plain.image().astype(int), smooth.image().astype(int)
    assert a.shape == b.shape == (SIZE[1], SIZE[0], 3)
    changed = np.abs(a - b).max(axis=2) > 8
    assert 0 < changed.sum() < 0.05 * changed.size
    plain.close()
    smooth.close()


def test_closed_parts_cull_their_inside_and_open_ones_do_not(models, states):
    """inside_faces: a closed outward-wound piece culls back faces, the same wound inwards
    front faces, an open surface or pieces wound both ways nothing; the scene's teeth (closed
    pieces) cull, its linings (open) do not, and the picture with the open mouth is the same
    as with every side drawn, to a few pixels."""
    pv = pytest.importorskip("pyvista")
    from animajaw.render.meshes import inside_faces

    sphere = pv.Sphere(radius=0.1)
    pts = np.asarray(sphere.points)
    tri = np.asarray(sphere.faces).reshape(-1, 4)[:, 1:]
    assert inside_faces(pts, tri) == "back"
    assert inside_faces(pts, tri[:, ::-1]) == "front"
    assert inside_faces(pts, tri[1:]) == "none"  # a hole
    two = np.vstack([pts, pts + 1.0])
    assert inside_faces(two, np.vstack([tri, tri[:, ::-1] + len(pts)])) == "none"
    assert inside_faces(two, np.vstack([tri, tri + len(pts)])) == "back"

    rest, closed, opened = states
    scene = _scene(models, rest, "three-quarter")
    view = scene.views[0]
    culling = {name: actor.prop.culling for (actor, _), name in
               zip(view.part_actors, [p.name for p in models.face.bones])}
    assert culling["upper_teeth"] == "back" and culling["palate"] == "none"
    scene.update(opened, FrameInfo(0.0, "commanded"))
    culled = scene.image().astype(int)
    for actor, _ in view.part_actors:
        actor.prop.culling = "none"
    drawn = scene.image().astype(int)
    changed = np.abs(culled - drawn).max(axis=2) > 0
    assert changed.sum() <= 0.001 * changed.size
    scene.close()
