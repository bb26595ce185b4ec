"""The demo's pictures when there is no window: a movie of the run and a contact sheet.

``demo_pictures(telemetry_path, out_dir)`` renders the read-back skin of the run to
``skin.mp4`` (``skin.gif`` if ffmpeg fails) and lays the key frames (mouth open, mid-chew,
swallowing: see ``tracks.key_frames``) out in a labelled grid, ``contact-sheet.png``. The key
frames are the movie's own frames, so the sheet shows exactly what the movie shows.

The skin: ``demo_models`` picks the default face at ``BAKED_NODES`` read off its bakes when
there is one for every skin mode the scene uses (found by ``animajaw.bake.cache``, or made now
when asked), and otherwise the face at ``DEMO_NODES`` brought to rest by Newton each frame.
"""

from __future__ import annotations

import logging
from collections import Counter
from pathlib import Path

import numpy as np

from animajaw.render.output import RenderOptions, TrackRenderer
from animajaw.render.parallel import RenderPool, render_split, split_workers
from animajaw.render.writer import EncodeError, FrameWriter
from animajaw.render.tracks import PoseTrack, key_frames, load_track

log = logging.getLogger(__name__)
DEMO_NODES = 2000
DEMO_FPS = 20.0
CAPTION_PX = 34


def contact_sheet(images: list[np.ndarray], labels: list[str], columns: int = 3) -> np.ndarray:
    """(H, W, 3) uint8: ``images`` (same size) in a grid, each with its label in a strip below."""
    from PIL import Image, ImageDraw, ImageFont

    h, w = images[0].shape[:2]
    columns = max(1, min(columns, len(images)))
    rows = -(-len(images) // columns)
    gap = 6
    sheet = Image.new("RGB", (columns * w + (columns + 1) * gap,
                              rows * (h + CAPTION_PX) + (rows + 1) * gap), (24, 26, 30))
    draw = ImageDraw.Draw(sheet)
    try:
        font = ImageFont.load_default(size=20)
    except TypeError:  # Pillow < 10.1: the bitmap font has one size
        font = ImageFont.load_default()
    for k, (img, label) in enumerate(zip(images, labels)):
        r, c = divmod(k, columns)
        x = gap + c * (w + gap)
        y = gap + r * (h + CAPTION_PX + gap)
        sheet.paste(Image.fromarray(np.asarray(img, dtype=np.uint8)), (x, y))
        draw.text((x + 8, y + h + 6), label, fill=(235, 235, 235), font=font)
    return np.asarray(sheet)


#: the camera each key frame of the contact sheet is seen from: the open mouth from the front,
#: the chew's sideways swing three-quarter, the Adam's apple's rise in profile
SHEET_CAMERAS = {"mouth open": "front", "mid-chew": "three-quarter", "swallowing": "profile"}


def _frame_labels(frames: PoseTrack, source: str) -> dict[int, str]:
    """{movie frame index: label} of the key frames, chosen among the movie's frames."""
    out = {}
    for label, i in key_frames(frames, source):
        pose = frames.poses(source)[i]
        extra = (f"throat up {1e3 * pose[4]:.1f} mm" if label == "swallowing"
                 else f"hinge {np.degrees(pose[0]):.1f} deg")
        out.setdefault(i, f"{label}   t = {frames.t_s[i]:.2f} s   {extra}")
    return out


def demo_models(mode: str = "auto", make: bool = False, progress: bool = False):
    """(FaceModels, solver) of the demo's skin: the default face at ``BAKED_NODES`` with
    "baked" when there is a bake (``make``: made now, with a progress bar, when there is not)
    for every skin mode ``mode`` uses; else the face at ``DEMO_NODES`` with "newton"."""
    from animajaw.bake.cache import BAKED_NODES, ensure_bake
    from animajaw.render.skinstream import FaceModels, find_bakes, modes_of

    models = FaceModels(BAKED_NODES)
    if make:
        for m in modes_of(mode):
            ensure_bake(models.model(m), progress=progress)
    if not find_bakes(models, mode):
        return models, "baked"
    return FaceModels(DEMO_NODES), "newton"


def demo_pictures(telemetry_path, out_dir, *, source: str = "readback", nodes: int = DEMO_NODES,
                  fps: float = DEMO_FPS, size=(640, 480), progress: bool = False,
                  models=None, solver: str = "newton") -> dict:
    """Write ``skin.mp4`` (or ``skin.gif``) and ``contact-sheet.png`` into ``out_dir``; returns
    {"movie": Path, "contact_sheet": Path, "solvers": {solver: frames}, "processes": how many
    drew the movie (several for a baked skin: ``render.parallel``)}. ``models`` and
    ``solver``: see ``demo_models`` (default: the face at ``nodes``, Newton). DataFileError
    for an unreadable telemetry file."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    track = load_track(telemetry_path)
    if not track.has_readback:
        source = "commanded"
    frames = track.resample(fps)
    wanted = _frame_labels(frames, source)
    opt = RenderOptions(source=source, size_px=tuple(size), fps=fps, nodes=nodes, solver=solver,
                        fallback="newton")
    processes = split_workers(opt, "movie", len(frames), None)
    if processes > 1:
        return _split_pictures(track, frames, opt, out_dir, wanted, models, processes, progress)
    renderer = TrackRenderer(frames, opt, models)
    captured: dict[int, np.ndarray] = {}
    movie = out_dir / "skin.mp4"
    from animajaw.render.sound import movie_sound

    sound = movie_sound(track, track.frame_start_s(), len(frames), fps)
    try:
        writer = FrameWriter(movie, fps, "movie", sound=sound)
    except Exception as exc:  # no usable ffmpeg: imageio raises several kinds
        log.warning("MP4 writer unavailable (%s); writing a GIF", exc)
        movie, writer = out_dir / "skin.gif", FrameWriter(out_dir / "skin.gif", fps, "gif")
    steps = range(len(frames))
    if progress:
        from tqdm import tqdm

        steps = tqdm(steps, desc="demo movie", unit="frame")

    def as_gif(exc):
        """The MP4 could not be written: start over as a GIF."""
        log.warning("MP4 writing failed (%s); writing a GIF instead", exc)
        writer.discard()
        renderer.close()
        return _gif_fallback(frames, opt, out_dir, wanted, models)

    try:
        for i in steps:
            image = renderer.image(i)
            if i in wanted:
                captured[i] = _sheet_image(renderer, i, wanted[i])
            try:
                writer.append(image)
            except Exception as exc:  # ffmpeg died mid-way
                if writer.kind != "movie":
                    raise
                return as_gif(exc)
        try:
            writer.close()
        except EncodeError as exc:  # ffmpeg failed at one of the last frames (encoded behind)
            if writer.kind != "movie":
                raise
            return as_gif(exc)
    except BaseException:
        writer.discard()
        raise
    finally:
        renderer.close()
    sheet = out_dir / "contact-sheet.png"
    _write_sheet(sheet, [captured[j] for j in sorted(wanted)], [wanted[j] for j in sorted(wanted)])
    return {"movie": movie, "contact_sheet": sheet, "solvers": dict(renderer.solvers), "processes": 1}


def _split_pictures(track, frames, opt, out_dir: Path, wanted, models, processes: int,
                    progress: bool) -> dict:
    """``demo_pictures`` for a skin whose frames are independent (baked): the movie drawn by
    ``processes`` (``render.parallel``), then the contact sheet's key frames drawn here."""
    from animajaw.render.skinstream import FaceModels
    from animajaw.render.sound import movie_sound

    models = models or FaceModels(opt.nodes)
    movie = out_dir / "skin.mp4"
    sound = movie_sound(track, track.frame_start_s(), len(frames), opt.fps)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(frames), desc="demo movie", unit="frame")
    try:
        with RenderPool(processes) as pool:
            _, solvers, _ = render_split(frames, movie, opt, models, pool, sound, bar)
    except EncodeError as exc:  # no usable ffmpeg: a GIF, drawn here
        log.warning("MP4 writing failed (%s); writing a GIF instead", exc)
        return _gif_fallback(frames, opt, out_dir, wanted, models)
    finally:
        if bar is not None:
            bar.close()
    renderer = TrackRenderer(frames, opt, models)
    try:
        captured = {i: _sheet_image(renderer, i, label) for i, label in wanted.items()}
    finally:
        renderer.close()
    sheet = out_dir / "contact-sheet.png"
    _write_sheet(sheet, [captured[j] for j in sorted(wanted)], [wanted[j] for j in sorted(wanted)])
    return {"movie": movie, "contact_sheet": sheet, "solvers": dict(solvers), "processes": processes}


def _sheet_image(renderer: TrackRenderer, i: int, label: str) -> np.ndarray:
    """Frame ``i`` for the contact sheet, seen from its key frame's camera (``SHEET_CAMERAS``);
    not counted among the movie's frames (``renderer.solvers``)."""
    camera = renderer.scene.camera
    counted = Counter(renderer.solvers)
    renderer.scene.set_camera(SHEET_CAMERAS.get(label.split("   ")[0], camera))
    try:
        return renderer.image(i)
    finally:
        renderer.scene.set_camera(camera)
        renderer.solvers = counted


def _write_sheet(path: Path, images, labels) -> None:
    import imageio.v2 as iio

    from animajaw.outputs import atomic_output

    with atomic_output(path) as tmp:
        iio.imwrite(tmp, contact_sheet(images, labels))


def _gif_fallback(frames, opt, out_dir: Path, wanted, models=None) -> dict:
    """Render the whole movie again as a GIF (after ffmpeg failed part-way)."""
    renderer = TrackRenderer(frames, opt, models)
    writer = FrameWriter(out_dir / "skin.gif", opt.fps, "gif")
    captured = {}
    try:
        for i in range(len(frames)):
            image = renderer.image(i)
            if i in wanted:
                captured[i] = _sheet_image(renderer, i, wanted[i])
            writer.append(image)
        writer.close()
    except BaseException:
        writer.discard()
        raise
    finally:
        renderer.close()
    sheet = out_dir / "contact-sheet.png"
    _write_sheet(sheet, [captured[j] for j in sorted(wanted)], [wanted[j] for j in sorted(wanted)])
    return {"movie": out_dir / "skin.gif", "contact_sheet": sheet, "solvers": dict(renderer.solvers),
            "processes": 1}
