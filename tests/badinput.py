"""The bad-input suite's material: a workspace of good and broken files of every type, and the
cases (command line, exit status, words the one error line must hold).

Used by tests/test_bad_input.py. Each case runs in its own copy of the workspace; ``{w}`` in an
argument is that folder. The expected words name the file or option, the key or value and what
was expected.
"""

from __future__ import annotations

import json
import re
import shutil
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from animajaw.resources import data_dir

RIG_TEXT = (data_dir("sim") / "rigs" / "hinge-xm430.toml").read_text()
PROFILE_TEXT = (data_dir("firmware_profiles") / "xm430-w350.toml").read_text()
KEYS = "[[keys]]\nt_s = 0.0\nopening_mm = 0.0\n\n[[keys]]\nt_s = 0.5\nopening_mm = 10.0\n"
CSV_HEADER = "t_s,hinge_rad,tx_m,ty_m,tz_m,throat_up_m,throat_forward_m\n"


@dataclass(frozen=True)
class Case:
    id: str
    argv: tuple[str, ...]
    code: int
    words: tuple[str, ...] = ()
    subprocess: bool = False  # also run as its own process under a memory limit

    def args(self, workspace: Path) -> list[str]:
        return [a.format(w=workspace) for a in self.argv]


def case(id, line, code, *words, sub=False) -> Case:
    return Case(id, tuple(line.split()), code, tuple(words), sub)


def _wav(path: Path, rate: int, samples: np.ndarray) -> None:
    from scipy.io import wavfile

    wavfile.write(path, rate, samples.astype(np.int16))


def _csv(rows) -> str:
    return CSV_HEADER + "".join(",".join(repr(float(v)) for v in r) + "\n" for r in rows)


def _json_traj(**over) -> str:
    doc = {"format": "animajaw-trajectory", "version": 1, "meta": {"motion": "x"}, "t_s": [0.0, 1.0],
           "hinge_rad": [0.0, 0.1], "translation_m": [[0, 0, 0]] * 2, "throat_m": [[0, 0]] * 2}
    doc.update(over)
    return json.dumps({k: v for k, v in doc.items() if v is not None})


def build_workspace(w: Path, telemetry_text: str) -> None:
    """Every input the cases read, good and broken (names say which)."""
    (w / "folder").mkdir()
    (w / "nobody.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\ng helper-tongue\nf 1 2 3\n")
    (w / "badvertex.obj").write_text("v 0 0 0\nv 1 zero 0\n")
    (w / "existing.jsonl").write_text(telemetry_text)
    (w / "t.jsonl").write_text(telemetry_text)
    lines = telemetry_text.splitlines()
    (w / "binary.jsonl").write_bytes(b"\xff\xfe\x00\x01 not text")
    (w / "empty.jsonl").write_text("")
    (w / "headerless.jsonl").write_text("\n".join(lines[1:]) + "\n")
    (w / "version99.jsonl").write_text("\n".join([lines[0].replace('"version":1', '"version":99')]
                                                 + lines[1:]) + "\n")
    tick = next(i for i, line in enumerate(lines) if '"type":"tick"' in line)
    no_k = list(lines)
    no_k[tick] = no_k[tick].replace('"k":', '"kk":', 1)
    (w / "tick-without-k.jsonl").write_text("\n".join(no_k) + "\n")
    nan = list(lines)
    nan[tick] = re.sub(r'"rb_pose":\[[^\]]*\]', '"rb_pose":[NaN,0,0,0,0,0]', nan[tick], count=1)
    assert nan[tick] != lines[tick]
    (w / "nan-readback.jsonl").write_text("\n".join(nan) + "\n")
    (w / "rate0.jsonl").write_text("\n".join([lines[0].replace('"rate_hz":100.0', '"rate_hz":0')]
                                             + lines[1:]) + "\n")
    # trajectories
    (w / "traj.csv").write_text(_csv([[0, 0, 0, 0, 0, 0, 0], [0.5, 0.2, 0, 0, 0, 0, 0], [1, 0, 0, 0, 0, 0, 0]]))
    (w / "hinge1e6.csv").write_text(_csv([[0, 0, 0, 0, 0, 0, 0], [1, 1e6, 0, 0, 0, 0, 0]]))
    (w / "span1e7.csv").write_text(_csv([[0, 0, 0, 0, 0, 0, 0], [1e7, 0.1, 0, 0, 0, 0, 0]]))
    (w / "negative-time.csv").write_text(_csv([[-5, 0, 0, 0, 0, 0, 0], [1, 0.1, 0, 0, 0, 0, 0]]))
    (w / "nan.csv").write_text(CSV_HEADER + "0,0,0,0,0,0,0\n1,nan,0,0,0,0,0\n")
    (w / "headerless.csv").write_text("0,0,0,0,0,0,0\n")
    (w / "binary.csv").write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00")
    (w / "meta-typo.csv").write_text('# meta: {"motoin": "chew"}\n' + _csv([[0, 0, 0, 0, 0, 0, 0]]))
    (w / "wide-open.csv").write_text(_csv([[0, 0, 0, 0, 0, 0, 0], [1, 1.2, 0, 0, 0, 0, 0]]))
    (w / "version99.json").write_text(_json_traj(version=99))
    (w / "key-typo.json").write_text(_json_traj(hinge_rads=[0, 0]))
    (w / "wrong-format.json").write_text(_json_traj(format="something-else"))
    (w / "bad-shape.json").write_text(_json_traj(translation_m=[[0, 0]] * 2))
    (w / "audio-meta.json").write_text(_json_traj(meta={"motion": "x", "audio": {"file": 3}}))
    (w / "audio-missing.json").write_text(_json_traj(meta={"motion": "x", "audio": {"file": str(w / "gone.wav")}}))
    # keyframes and scenes
    kf = w / "motions"
    kf.mkdir()
    (kf / "ok.toml").write_text(KEYS)
    (kf / "t1e7.toml").write_text(KEYS.replace("t_s = 0.5", "t_s = 1e7"))
    (kf / "negative.toml").write_text(KEYS.replace("t_s = 0.0", "t_s = -5.0"))
    (kf / "jaw-mm.toml").write_text(KEYS.replace("opening_mm = 10.0", "jaw_mm = 10.0"))
    (kf / "hinge57e6.toml").write_text("[[keys]]\nt_s = 0.0\n\n[[keys]]\nt_s = 1.0\nhinge_deg = 57e6\n")
    (kf / "ease.toml").write_text(KEYS + "ease = 'bounce'\n")
    (kf / "opening80.toml").write_text(KEYS.replace("opening_mm = 10.0", "opening_mm = 80.0"))
    (kf / "no-time.toml").write_text("[[keys]]\nopening_mm = 3.0\n")
    (kf / "top-typo.toml").write_text("nmae = 'x'\n" + KEYS)
    (kf / "syntax.toml").write_text("[[keys]\nt_s = 0\n")
    scenes = w / "scenes"
    scenes.mkdir()
    (scenes / "cycles1e8.toml").write_text("[[steps]]\nmotion = 'chew'\nparams = { cycles = 100000000 }\n")
    (scenes / "key-typo.toml").write_text("rate_hz = 200.0\n[[steps]]\nmotoin = 'eat'\n")
    (scenes / "rate0.toml").write_text("rate_hz = 0\n[[steps]]\nmotion = 'eat'\n")
    (scenes / "motion-typo.toml").write_text("[[steps]]\nmotion = 'chwe'\n")
    (scenes / "param-typo.toml").write_text("[[steps]]\nmotion = 'chew'\nparams = { cylces = 2 }\n")
    (scenes / "audio-missing.toml").write_text("[[steps]]\naudio = 'nope.wav'\n")
    (scenes / "audio-and-motion.toml").write_text("[[steps]]\naudio = '../ok.wav'\nmotion = 'eat'\n")
    (scenes / "audio-param.toml").write_text("[[steps]]\naudio = '../ok.wav'\nparams = { max_mm = 99 }\n")
    # audio and lip sync
    (w / "tiny.wav").write_bytes(b"RIFF\x10\x00\x00\x00WAVEfmt \x10\x00\x00\x00")
    _wav(w / "ok.wav", 16000, np.sin(np.arange(16000) * 0.3) * 20000)
    data = (w / "ok.wav").read_bytes()
    (w / "truncated.wav").write_bytes(data[: len(data) // 2])
    _wav(w / "rate100.wav", 100, np.zeros(200))
    (w / "negative.json").write_text(json.dumps({"mouthCues": [{"start": -1.0, "end": 0.5, "value": "A"}]}))
    (w / "cue-typo.json").write_text(json.dumps({"mouthCues": [{"start": 0.0, "end": 0.5, "valeu": "A"}]}))
    (w / "shape.json").write_text(json.dumps({"mouthCues": [{"start": 0.0, "end": 0.5, "value": "Z"}]}))
    (w / "top-typo.json").write_text(json.dumps({"mouthcues": [], "metadata": {}}))
    (w / "negative.tsv").write_text("-0.5\tA\n0.2\tB\n")
    (w / "backwards.tsv").write_text("0.5\tA\n0.2\tB\n")
    # rigs
    rigs = w / "rigs"
    rigs.mkdir()
    for name, old, new in [
        ("incisor0", "incisor_mm = [0.0, -40.0, 88.0]", "incisor_mm = [0.0, 0.0, 0.0]"),
        ("joint-key", 'drives = "hinge"', 'drives = "hinge"\nspeed = 3'),
        ("limits-nan", "limits_deg = [-66.0, 3.0]", "limits_deg = [-66.0, nan]"),
        ("speed1e9", "velocity_limit_deg_s = 240.0", "velocity_limit_deg_s = 1e9"),
        ("model-typo", 'model = "xm430-w350"', 'model = "xm430-w35"'),
        ("top-typo", "[envelope]", "[envelop]"),
        ("syntax", "[envelope]", "[envelope"),
        ("linkage-key", 'type = "horn_push_rod"', 'type = "horn_push_rod"\ncrank_mm = 3.0'),
        ("lead-huge", "lead_ms = 10.2", "lead_ms = 1e6"),
        ("response-key", "lead_ms = 10.2", "lag_ms = 10.2"),
    ]:
        assert old in RIG_TEXT, old
        (rigs / f"{name}.toml").write_text(RIG_TEXT.replace(old, new, 1))
    (rigs / "binary.toml").write_bytes(b"\xff\xd8\xff\xe0 jpeg")
    (rigs / "good.toml").write_text(RIG_TEXT)
    # profiles (a profile's file name is its key)
    for folder, old, new in [("address-typo", "address = 116", "adress = 116"),
                             ("size3", "address = 116, size = 4", "address = 116, size = 3")]:
        (w / folder).mkdir()
        assert old in PROFILE_TEXT
        (w / folder / "xm430-w350.toml").write_text(PROFILE_TEXT.replace(old, new, 1))
    # calibration readings, a face mesh without regions, a region sidecar
    (w / "readings.json").write_text(json.dumps({"jaw": [1536, 2286, 1502]}))
    (w / "readings-binary.json").write_bytes(b"\xff\xfe\xfd")
    (w / "not-a-mesh.obj").write_text("this is not a mesh\n")
    import meshio

    pts = np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0.1, 0.1, 0.02]], dtype=float)
    meshio.write(w / "no-regions.vtk", meshio.Mesh(pts, [("triangle", np.array([[0, 1, 2], [1, 3, 2]]))]))
    (w / "precious.txt").write_text("recorded data")
    (w / "regions-null.json").write_text(json.dumps({"regions": [None, 1, 2, 3]}))
    (w / "long.csv").write_text(_csv([[0, 0, 0, 0, 0, 0, 0], [3600, 0.1, 0, 0, 0, 0, 0]]))


def copy_workspace(src: Path, dst: Path) -> None:
    shutil.copytree(src, dst, symlinks=True)


R = "run --virtual --rig hinge-xm430 --motion {w}/motions/ok.toml"
S = "simulate {w}/traj.csv --nodes 300 --out {w}/x.npz"
RT = "render {w}/t.jsonl --nodes 300"
CAL = "calibrate --rig hinge-xm430"
TUNE = "tune {w}/t.jsonl"
VB = "virtual-bus --servo 1:xm430-w350"

CASES = [
    # ---- face ----
    case("face-missing-obj", "face import-makehuman {w}/missing.obj --out {w}/h.ply", 1, "missing.obj",
         "an existing OBJ file"),
    case("face-binary-obj", "face import-makehuman {w}/binary.jsonl --out {w}/h.ply", 1, "binary.jsonl"),
    case("face-no-body", "face import-makehuman {w}/nobody.obj --out {w}/h.ply", 1, "nobody.obj",
         "group = 'body'"),
    case("face-bad-vertex", "face import-makehuman {w}/badvertex.obj --out {w}/h.ply", 1, "badvertex.obj",
         "line 2", "v X Y Z"),
    case("face-out-is-input", "face import-makehuman {w}/nobody.obj --out {w}/nobody.obj", 2, "--out",
         "ending in"),
    case("face-out-suffix", "face import-makehuman {w}/nobody.obj --out {w}/h.txt", 2, "--out", ".ply"),
    case("face-out-folder", "face import-makehuman {w}/nobody.obj --out {w}/folder", 2, "--out"),
    case("face-out-unwritable", "face import-makehuman {w}/nobody.obj --out /proc/h.ply", 1, "/proc/h.ply",
         "writable"),
    # ---- run ----
    case("run-rate-0", R + " --rate 0", 2, "--rate = '0'", "> 0 and <= 1000 Hz", sub=True),
    case("run-rate-negative", R + " --rate -100", 2, "--rate = '-100'"),
    case("run-rate-nan", R + " --rate nan", 2, "--rate = 'nan'"),
    case("run-rate-inf", R + " --rate inf", 2, "--rate = 'inf'"),
    case("run-rate-1e9", R + " --virtual-time --rate 1e9", 2, "--rate = '1e9'"),
    case("run-baud-0", R + " --baud 0", 2, "--baud = '0'", "a baud rate"),
    case("run-baud-servo-lacks", R + " --baud 19200", 2, "--baud = 19200", "servo 1 (xm430-w350)"),
    case("run-faults-no-servo", R + " --faults lose=99@1s", 2, "servo 99", "a servo of the bus (1)", sub=True),
    case("run-faults-probability", R + " --faults drop=2", 2, "drop = '2'", "probability"),
    case("run-faults-delay", R + " --faults delay=5s", 2, "delay = '5s'", "<= 1 s"),
    case("run-faults-key", R + " --faults dorp=0.1", 2, "dorp", "did you mean 'drop'?"),
    case("run-faults-time", R + " --faults lose=1@1.2.3s", 2, "'1.2.3s'", "a time such as 5s"),
    case("run-faults-twice", R + " --faults drop=0.1,drop=0.2", 2, "drop = '0.2'", "drop given once"),
    case("run-rig-folder", "run --virtual --rig {w}/folder", 1, "folder", "a rig file, not a folder"),
    case("run-rig-name-typo", "run --virtual --rig hinge-xm43", 1, "hinge-xm43", "did you mean 'hinge-xm430'?"),
    case("run-rig-incisor", "run --virtual --rig {w}/rigs/incisor0.toml", 1, "incisor_mm",
         "whose distance from the condylar axis is a number >= 30"),
    case("run-rig-joint-key", "run --virtual --rig {w}/rigs/joint-key.toml", 1, "joints[0].speed", "a known key"),
    case("run-rig-limits-nan", "run --virtual --rig {w}/rigs/limits-nan.toml", 1, "joints[0].limits_deg", "finite"),
    case("run-rig-speed", "run --virtual --rig {w}/rigs/speed1e9.toml", 1, "velocity_limit_deg_s", "<= 10000"),
    case("run-rig-model-typo", "run --virtual --rig {w}/rigs/model-typo.toml", 1, "joints[0].servo.model",
         "did you mean 'xm430-w350'?"),
    case("run-rig-top-typo", "run --virtual --rig {w}/rigs/top-typo.toml", 1, "envelop", "did you mean 'envelope'?"),
    case("run-rig-syntax", "run --virtual --rig {w}/rigs/syntax.toml", 1, "syntax.toml", "valid TOML"),
    case("run-rig-binary", "run --virtual --rig {w}/rigs/binary.toml", 1, "binary.toml", "UTF-8 text"),
    case("run-rig-linkage-key", "run --virtual --rig {w}/rigs/linkage-key.toml", 1, "joints[0].linkage.crank_mm",
         "a known key"),
    case("run-telemetry-folder", R + " --telemetry {w}/folder", 1, "--telemetry", "this is a folder"),
    case("run-telemetry-unwritable", R + " --telemetry /proc/animajaw.jsonl", 1, "--telemetry", "a writable place"),
    case("run-telemetry-exists", R + " --telemetry {w}/existing.jsonl", 1, "existing.jsonl", "use --overwrite",
         sub=True),
    case("run-telemetry-is-input", R + " --telemetry {w}/motions/ok.toml --overwrite", 1, "ok.toml",
         "a file other than the input"),
    case("run-watchdog", R + " --watchdog-ms -5", 2, "--watchdog-ms = '-5'", "<= 2540 ms"),
    case("run-latency-nan", R + " --latency-ms nan", 2, "--latency-ms = 'nan'"),
    case("run-motion-missing", "run --virtual --rig hinge-xm430 --motion nope", 1, "motion = 'nope'",
         "a registered motion"),
    case("run-motion-tiny-wav", "run --virtual --rig hinge-xm430 --motion {w}/tiny.wav", 1, "tiny.wav",
         "a complete, readable WAV file"),
    case("run-motion-truncated-wav", "run --virtual --rig hinge-xm430 --motion {w}/truncated.wav", 1,
         "truncated.wav", "a complete, readable WAV file", sub=True),
    case("run-audio-offset-range", R + " --audio-offset-ms 5000", 2, "--audio-offset-ms = '5000'", "<= 2000 ms"),
    case("run-audio-offset-nan", R + " --audio-offset-ms nan", 2, "--audio-offset-ms = 'nan'"),
    case("run-audio-offset-silent", R + " --audio-offset-ms 50", 2, "--audio-offset-ms", "a motion with a voice"),
    case("run-audio-meta", "run --virtual --rig hinge-xm430 --motion {w}/audio-meta.json", 1, "meta.audio",
         "an object", "WAV path"),
    case("run-audio-missing", "run --virtual --rig hinge-xm430 --motion {w}/audio-missing.json", 1, "gone.wav"),
    case("run-mic-virtual-time", "run --virtual --virtual-time --rig hinge-xm430 --motion mic", 2, "--virtual-time",
         "real time with --motion mic"),
    case("run-mic-param", "run --virtual --rig hinge-xm430 --motion mic --param duration_s=0", 2, "duration_s",
         "> 0 and <= 3600 s"),
    case("run-mic-param-typo", "run --virtual --rig hinge-xm430 --motion mic --param gain=2", 2, "gain",
         "K one of"),
    case("run-port-missing", "run --rig hinge-xm430 --port {w}/no-such-port", 1, "--port", "an existing serial port"),
    case("run-port-file", "run --rig hinge-xm430 --port {w}/precious.txt", 1, "--port", "this is a file"),
    case("run-virtual-time-port", "run --rig hinge-xm430 --port /dev/null --virtual-time", 2, "--virtual-time",
         "--virtual as well"),
    case("run-faults-port", "run --rig hinge-xm430 --port /dev/null --faults drop=0.1", 2, "--faults",
         "--virtual as well"),
    case("run-param-typo", "run --virtual --rig hinge-xm430 --motion chew --param cylces=2", 2, "cylces",
         "K one of"),
    case("run-motion-keyframe-typo", "run --virtual --rig hinge-xm430 --motion {w}/motions/jaw-mm.toml", 1,
         "keys[1].jaw_mm", "a known key"),
    case("run-no-where", "run --rig hinge-xm430", 2, "one of the arguments --port --virtual is required"),
    # ---- demo ----
    case("demo-rate-0", "demo --rate 0 --out {w}/demo", 2, "--rate = '0'"),
    case("demo-rate-nan", "demo --rate nan --out {w}/demo", 2, "--rate = 'nan'"),
    case("demo-out-file", "demo --out {w}/precious.txt", 1, "precious.txt", "a folder (this is a file)", sub=True),
    case("demo-out-unwritable", "demo --out /proc/animajaw-demo", 1, "--out", "a writable place"),
    case("demo-faults", "demo --faults lose=9@1s --out {w}/demo", 2, "servo 9", "a servo of the bus"),
    case("demo-rig-folder", "demo --rig {w}/folder --out {w}/demo", 1, "a rig file, not a folder"),
    case("demo-motion", "demo --motion nope --out {w}/demo", 1, "motion = 'nope'"),
    case("demo-default-dir-unchanged", "demo --rate 0", 2, "--rate"),
    # ---- trajectory ----
    case("trajectory-rate-0", "trajectory chew --rate 0 --out {w}/x.csv", 2, "--rate = '0'"),
    case("trajectory-rate-1e8", "trajectory chew --rate 1e8 --out {w}/x.csv", 2, "--rate = '1e8'", sub=True),
    case("trajectory-out-unwritable", "trajectory chew --out /proc/x.csv", 1, "--out", "a writable place"),
    case("trajectory-out-suffix", "trajectory chew --out {w}/x.txt", 2, "--out = '{w}/x.txt'", ".csv or .json"),
    case("trajectory-out-folder", "trajectory chew --out {w}/folder", 1, "--out", "this is a folder"),
    case("trajectory-out-is-input", "trajectory {w}/traj.csv --out {w}/traj.csv", 1, "a file other than the input"),
    case("trajectory-cycles-float", "trajectory chew --param cycles=1e8 --out {w}/x.csv", 2, "cycles = '1e8'",
         "an integer"),
    case("trajectory-cycles-huge", "trajectory chew --param cycles=100000000 --out {w}/x.csv", 2, "chew",
         "<= 3600 s"),
    case("trajectory-param-nan", "trajectory chew --param rate=nan --out {w}/x.csv", 2, "rate nan"),
    case("trajectory-param-typo", "trajectory chew --param speed=2 --out {w}/x.csv", 2, "speed", "K one of"),
    case("trajectory-param-twice", "trajectory chew --param cycles=1 --param cycles=2 --out {w}/x.csv", 2,
         "'cycles=2'", "cycles given once"),
    case("trajectory-motion-typo", "trajectory chwe --out {w}/x.csv", 1, "chwe", "did you mean 'chew'?"),
    case("keyframes-t-1e7", "trajectory {w}/motions/t1e7.toml --out {w}/x.csv", 1, "keys[1].t_s = 10000000.0",
         "<= 3600 s", sub=True),
    case("keyframes-negative-time", "trajectory {w}/motions/negative.toml --out {w}/x.csv", 1,
         "keys[0].t_s = -5.0", ">= 0"),
    case("keyframes-key-typo", "trajectory {w}/motions/jaw-mm.toml --out {w}/x.csv", 1, "keys[1].jaw_mm",
         "a known key (did you mean"),
    case("keyframes-hinge-57e6", "trajectory {w}/motions/hinge57e6.toml --out {w}/x.csv", 1, "keys[1].hinge_deg",
         "<= 180 deg"),
    case("keyframes-ease", "trajectory {w}/motions/ease.toml --out {w}/x.csv", 1, "keys[1].ease = 'bounce'",
         "one of step, linear, smooth"),
    case("keyframes-opening", "trajectory {w}/motions/opening80.toml --out {w}/x.csv", 1, "keys[1].opening_mm",
         "<= 50 mm"),
    case("keyframes-no-time", "trajectory {w}/motions/no-time.toml --out {w}/x.csv", 1, "keys[0].t_s = None"),
    case("keyframes-top-typo", "trajectory {w}/motions/top-typo.toml --out {w}/x.csv", 1, "nmae",
         "did you mean 'name'?"),
    case("keyframes-syntax", "trajectory {w}/motions/syntax.toml --out {w}/x.csv", 1, "syntax.toml", "valid TOML"),
    case("keyframes-param", "trajectory {w}/motions/ok.toml --param rate=2 --out {w}/x.csv", 2, "--param",
         "takes none"),
    case("scene-cycles-1e8", "trajectory {w}/scenes/cycles1e8.toml --out {w}/x.csv", 1, "steps[0]", "<= 3600 s",
         sub=True),
    case("scene-key-typo", "trajectory {w}/scenes/key-typo.toml --out {w}/x.csv", 1, "steps[0].motoin",
         "did you mean 'motion'?"),
    case("scene-rate-0", "trajectory {w}/scenes/rate0.toml --out {w}/x.csv", 1, "rate_hz = 0", "> 0"),
    case("scene-motion-typo", "trajectory {w}/scenes/motion-typo.toml --out {w}/x.csv", 1, "steps[0].motion",
         "did you mean 'chew'?"),
    case("scene-param-typo", "trajectory {w}/scenes/param-typo.toml --out {w}/x.csv", 1, "steps[0]", "cylces"),
    case("scene-audio-missing", "trajectory {w}/scenes/audio-missing.toml --out {w}/x.csv", 1,
         "steps[0].audio = 'nope.wav'", "a WAV file in"),
    case("scene-audio-and-motion", "trajectory {w}/scenes/audio-and-motion.toml --out {w}/x.csv", 1,
         "steps[0]", "one of motion or audio"),
    case("scene-audio-param", "trajectory {w}/scenes/audio-param.toml --out {w}/x.csv", 1, "steps[0].params",
         "max_mm"),
    case("wav-tiny", "trajectory {w}/tiny.wav --out {w}/x.csv", 1, "tiny.wav", "a complete, readable WAV file"),
    case("wav-truncated", "trajectory {w}/truncated.wav --out {w}/x.csv", 1, "truncated.wav",
         "a complete, readable WAV file"),
    case("wav-rate", "trajectory {w}/rate100.wav --out {w}/x.csv", 1, "sample_rate = 100", ">= 1000"),
    case("wav-param", "trajectory {w}/ok.wav --param max_mm=99 --out {w}/x.csv", 2, "max_mm", "<= 25 mm"),
    case("wav-param-typo", "trajectory {w}/ok.wav --param max_m=9 --out {w}/x.csv", 2, "max_m",
         "did you mean 'max_mm'?"),
    case("wav-param-twice", "trajectory {w}/ok.wav --param max_mm=5 --param max_mm=6 --out {w}/x.csv", 2,
         "'max_mm=6'", "max_mm given once"),
    case("rhubarb-negative-start", "trajectory {w}/negative.json --out {w}/x.csv", 1, "mouthCues[0].start = -1.0",
         ">= 0"),
    case("rhubarb-cue-typo", "trajectory {w}/cue-typo.json --out {w}/x.csv", 1, "mouthCues[0].valeu",
         "did you mean 'value'?"),
    case("rhubarb-shape", "trajectory {w}/shape.json --out {w}/x.csv", 1, "mouthCues[0].value = 'Z'"),
    case("rhubarb-top-typo", "trajectory {w}/top-typo.json --out {w}/x.csv", 1, "mouthcues"),
    case("rhubarb-tsv-negative", "trajectory {w}/negative.tsv --out {w}/x.csv", 1, "line 1.time = '-0.5'"),
    case("rhubarb-tsv-backwards", "trajectory {w}/backwards.tsv --out {w}/x.csv", 1, "line 2.time = '0.2'",
         "increasing"),
    # ---- commands ----
    case("commands-out-is-input", "commands full-6dof {w}/traj.csv --out {w}/traj.csv", 1,
         "a file other than the input", sub=True),
    case("commands-out-is-rig", "commands {w}/rigs/good.toml {w}/traj.csv --out {w}/rigs/good.toml", 1,
         "a file other than the input"),
    case("commands-out-folder", "commands full-6dof {w}/traj.csv --out {w}/folder", 1, "this is a folder"),
    case("commands-rate-0", "commands full-6dof {w}/traj.csv --rate 0 --out {w}/c.csv", 2, "--rate = '0'"),
    case("commands-rig-folder", "commands {w}/folder {w}/traj.csv --out {w}/c.csv", 1, "a rig file, not a folder"),
    case("commands-trajectory-missing", "commands full-6dof {w}/nope.csv --out {w}/c.csv", 1,
         "an existing trajectory file"),
    case("commands-hinge-1e6", "commands full-6dof {w}/hinge1e6.csv --out {w}/c.csv", 1, "hinge_rad[1] = 1000000.0",
         "<= 3.14159", sub=True),
    case("commands-time-span", "commands full-6dof {w}/span1e7.csv --out {w}/c.csv", 1, "t_s[1] = 10000000.0",
         "<= 3600 s"),
    case("commands-negative-time", "commands full-6dof {w}/negative-time.csv --out {w}/c.csv", 1, "t_s[0] = -5.0"),
    case("commands-nan", "commands full-6dof {w}/nan.csv --out {w}/c.csv", 1, "row 2.hinge_rad = 'nan'",
         "a finite number"),
    case("commands-headerless", "commands full-6dof {w}/headerless.csv --out {w}/c.csv", 1, "header"),
    case("commands-binary", "commands full-6dof {w}/binary.csv --out {w}/c.csv", 1, "binary.csv", "UTF-8 text"),
    case("commands-meta-typo", "commands full-6dof {w}/meta-typo.csv --out {w}/c.csv", 1, "meta.motoin",
         "did you mean 'motion'?"),
    case("commands-json-version", "commands full-6dof {w}/version99.json --out {w}/c.csv", 1, "version = 99",
         "a supported format version (1)"),
    case("commands-json-key", "commands full-6dof {w}/key-typo.json --out {w}/c.csv", 1, "hinge_rads",
         "did you mean 'hinge_rad'?"),
    case("commands-json-format", "commands full-6dof {w}/wrong-format.json --out {w}/c.csv", 1,
         "format = 'something-else'"),
    case("commands-json-shape", "commands full-6dof {w}/bad-shape.json --out {w}/c.csv", 1, "translation_m",
         "shape (N, 3)"),
    # ---- simulate ----
    case("simulate-nodes-0", S + " --nodes 0", 2, "--nodes = '0'", ">= 300 and <= 100000"),
    case("simulate-nodes-1e8", S + " --nodes 100000000", 2, "--nodes = '100000000'"),
    case("simulate-rate-nan", S + " --rate nan", 2, "--rate = 'nan'", "fps"),
    case("simulate-frames-negative", S + " --frames -3", 2, "--frames = '-3'", ">= 1"),
    case("simulate-tol-negative", S + " --tol -1", 2, "--tol = '-1'", sub=True),
    case("simulate-tol-0", S + " --tol 0", 2, "--tol = '0'"),
    case("simulate-solver", S + " --solver rk5", 2, "--solver = 'rk5'", "did you mean 'rk4'?"),
    case("simulate-bend-negative", S + " --bend-modulus -1", 2, "--bend-modulus = '-1'"),
    case("simulate-tissue-negative", S + " --tissue-stiffness -1", 2, "--tissue-stiffness = '-1'"),
    case("simulate-out-is-input", "simulate {w}/traj.csv --nodes 300 --out {w}/traj.csv", 1,
         "a file other than the input"),
    case("simulate-out-unwritable", "simulate {w}/traj.csv --nodes 300 --out /proc/x.npz", 1, "a writable place"),
    case("simulate-out-suffix", "simulate {w}/traj.csv --nodes 300 --out {w}/x.dat", 2, "ending in .npz"),
    case("simulate-vtu-dir-file", S + " --vtu-dir {w}/precious.txt", 1, "--vtu-dir", "a folder (this is a file)"),
    case("simulate-vtu-dir-is-out", S + " --vtu-dir {w}/x.npz", 2, "--vtu-dir", "a folder other than --out"),
    case("simulate-name-typo", "simulate chewin --nodes 300 --out {w}/x.npz", 1, "chewin",
         "did you mean 'chewing'?"),
    case("simulate-wide-open", "simulate {w}/wide-open.csv --nodes 300 --out {w}/x.npz", 1, "frame",
         "the skin is made for"),
    case("simulate-hinge-1e6", "simulate {w}/hinge1e6.csv --nodes 300 --out {w}/x.npz", 1, "hinge_rad[1]"),
    case("simulate-face-missing", "simulate {w}/traj.csv --face {w}/nope.obj --out {w}/x.npz", 1, "nope.obj"),
    case("simulate-face-not-mesh", "simulate {w}/traj.csv --face {w}/not-a-mesh.obj --out {w}/x.npz", 1,
         "not-a-mesh.obj", "triangles or quads"),
    case("simulate-face-no-regions", "simulate {w}/traj.csv --face {w}/no-regions.vtk --out {w}/x.npz", 1,
         "no-regions.vtk"),
    case("simulate-regions-binary", "simulate {w}/traj.csv --face {w}/no-regions.vtk --regions "
         "{w}/readings-binary.json --out {w}/x.npz", 1, "readings-binary.json", "UTF-8 text"),
    case("simulate-regions-null", "simulate {w}/traj.csv --face {w}/no-regions.vtk --regions "
         "{w}/regions-null.json --out {w}/x.npz", 1, "regions = None", "a region code"),
    case("simulate-regions-alone", S + " --regions {w}/readings.json", 2, "--regions", "--face as well"),
    case("simulate-memory", "simulate {w}/long.csv --nodes 100000 --rate 120 --out {w}/x.npz", 1,
         "would need about", "of memory", sub=True),
    # ---- render and view ----
    case("render-nodes-1e8", RT + " --nodes 100000000 --out {w}/x.png", 2, "--nodes = '100000000'", sub=True),
    case("render-size-huge", RT + " --size 100000x100000 --out {w}/x.png", 2, "--size = '100000x100000'",
         "<= 4096 px", sub=True),
    case("render-audio-missing", "render {w}/audio-missing.json --out {w}/x.mp4", 1, "gone.wav"),
    case("render-audio-meta", "render {w}/audio-meta.json --out {w}/x.mp4", 1, "meta.audio", "WAV path"),
    case("render-start-nan", RT + " --start nan --out {w}/x.png", 2, "--start = 'nan'"),
    case("render-aa-ssaa", RT + " --aa ssaa --out {w}/x.png", 2, "--aa invalid choice: 'ssaa'"),
    case("render-error-mm-0", RT + " --error-mm 0 --out {w}/x.png", 2, "--error-mm = '0'"),
    case("render-fps-0", RT + " --fps 0 --out {w}/x.png", 2, "--fps = '0'"),
    case("render-out-is-input", RT + " --out {w}/t.jsonl", 1, "t.jsonl"),
    case("render-out-webm", RT + " --out {w}/x.webm", 1, "x.webm", "a .mp4"),
    case("render-pattern-format", RT + " --out {w}/x_%q.png", 1, "a PNG pattern with one number"),
    case("render-pattern-key", RT + " --out {w}/x_{{y}}.png", 1, "a PNG pattern with one number"),
    case("render-pattern-two", RT + " --out {w}/x_%d_%d.png", 1, "a PNG pattern with one number"),
    case("render-out-unwritable", RT + " --out /proc/frames/", 1, "a writable place"),
    case("render-binary", "render {w}/binary.jsonl --out {w}/x.png", 1, "binary.jsonl", "UTF-8 text", sub=True),
    case("render-empty", "render {w}/empty.jsonl --out {w}/x.png", 1, "empty.jsonl", "a telemetry header"),
    case("render-headerless", "render {w}/headerless.jsonl --out {w}/x.png", 1, "headerless.jsonl",
         'format "animajaw-telemetry"'),
    case("render-version", "render {w}/version99.jsonl --out {w}/x.png", 1, "line 1.version = 99"),
    case("render-nan-readback", "render {w}/nan-readback.jsonl --nodes 300 --out {w}/x.png", 1, ".rb_pose",
         "six finite numbers"),
    case("plot-nan-readback", "plot {w}/nan-readback.jsonl --out {w}/p.png", 1, ".rb_pose = [nan"),
    case("render-range", RT + " --start 50 --end 60 --out {w}/x.png", 1, "--start/--end", "a time range inside"),
    case("render-trajectory-readback", "render {w}/traj.csv --source readback --nodes 300 --out {w}/x.png", 1,
         "--source", "commanded"),
    case("render-wide-open", "render {w}/wide-open.csv --nodes 300 --out {w}/x.png", 1, "commanded pose",
         "the skin is made for"),
    case("render-memory", RT + " --nodes 100000 --size 4096x4096 --source both --out {w}/x.mp4", 1,
         "would need about", "of memory"),
    case("view-binary", "view {w}/binary.jsonl", 1, "binary.jsonl", sub=True),
    case("view-nodes", "view {w}/t.jsonl --nodes 5", 2, "--nodes = '5'"),
    case("view-fps", "view {w}/t.jsonl --fps 0", 2, "--fps = '0'"),
    case("view-size", "view {w}/t.jsonl --size 1x1", 2, "--size = '1x1'"),
    case("view-wide-open", "view {w}/wide-open.csv", 1, "the skin is made for"),
    case("view-follow-folder", "view {w}/folder --follow", 1, "folder", "not a folder"),
    # ---- plot ----
    case("plot-out-is-input", "plot {w}/t.jsonl --out {w}/t.jsonl", 1, "a file other than the input", sub=True),
    case("plot-binary", "plot {w}/binary.jsonl --out {w}/p.png", 1, "binary.jsonl", "UTF-8 text"),
    case("plot-empty", "plot {w}/empty.jsonl --out {w}/p.png", 1, "a telemetry header"),
    case("plot-unwritable", "plot {w}/t.jsonl --out /proc/p.png", 1, "a writable place"),
    case("plot-out-folder", "plot {w}/t.jsonl --out {w}/folder", 1, "this is a folder"),
    case("plot-out-not-png", "plot {w}/t.jsonl --out {w}/p.jpg", 2, "--out", "p.jpg", "ending in .png"),
    case("plot-size", "plot {w}/t.jsonl --size 1x1 --out {w}/p.png", 2, "--size = '1x1'", ">= 100"),
    case("plot-joint", "plot {w}/t.jsonl --joints nope --out {w}/p.png", 1, "no joint 'nope'"),
    case("plot-tick-without-k", "plot {w}/tick-without-k.jsonl --out {w}/p.png", 1, "line", ".k"),
    case("plot-version", "plot {w}/version99.jsonl --out {w}/p.png", 1, "version = 99"),
    case("plot-rate-0", "plot {w}/rate0.jsonl --out {w}/p.png", 1, "rate_hz = 0", "a positive number"),
    case("plot-missing", "plot {w}/nope.jsonl --out {w}/p.png", 1, "an existing JSON Lines telemetry file"),
    # ---- profiles ----
    case("profiles-unknown", "profiles nope", 1, "no firmware profile for model 'nope'"),
    case("profiles-typo", "profiles xm430-w35", 1, "did you mean 'xm430-w350'?"),
    case("profiles-file-folder", "profiles --file {w}/folder", 1, "not a folder"),
    case("profiles-file-binary", "profiles --file {w}/rigs/binary.toml", 1, "UTF-8 text"),
    case("profiles-file-key-typo", "profiles --file {w}/address-typo/xm430-w350.toml", 1,
         "items.goal_position.adress", "did you mean 'address'?"),
    case("profiles-file-size", "profiles --file {w}/size3/xm430-w350.toml", 1, "items.goal_position.size = 3",
         "1, 2 or 4"),
    # ---- calibrate ----
    case("calibrate-readings-short", CAL + " --readings jaw_hinge=1,2 --out {w}/c.toml", 1,
         "JOINT=ZERO,LOWER,UPPER"),
    case("calibrate-readings-joint", CAL + " --readings jaw=1536,2286,1502 --out {w}/c.toml", 1, "'jaw'",
         "did you mean 'jaw_hinge'?"),
    case("calibrate-readings-json-joint", CAL + " --readings {w}/readings.json --out {w}/c.toml", 1, "'jaw'"),
    case("calibrate-readings-binary", CAL + " --readings {w}/readings-binary.json --out {w}/c.toml", 1,
         "readings-binary.json", "UTF-8 text"),
    case("calibrate-out-unwritable", CAL + " --readings jaw_hinge=1536,2286,1502 --out /proc/c.toml", 1,
         "a writable place"),
    case("calibrate-out-is-readings", CAL + " --readings {w}/readings.json --out {w}/readings.json", 1,
         "a file other than the input"),
    case("calibrate-joint", CAL + " --readings jaw_hinge=1536,2286,1502 --joint jaw --out {w}/c.toml", 2,
         "--joint = 'jaw'", "did you mean 'jaw_hinge'?"),
    case("calibrate-port", CAL + " --port {w}/no-such-port", 1, "an existing serial port"),
    case("calibrate-virtual-no-readings", CAL + " --virtual --out {w}/c.toml", 1, "--virtual needs --readings"),
    case("calibrate-baud", CAL + " --baud 0 --readings jaw_hinge=1536,2286,1502 --out {w}/c.toml", 2,
         "--baud = '0'"),
    case("calibrate-readings-range", CAL + " --readings jaw_hinge=1536,2286,99999 --out {w}/c.toml", 1,
         "99999", "position range"),
    case("calibrate-response-nowhere", CAL + " --response --out {w}/c.toml", 2, "--response",
         "--port PORT (the rig) or --virtual as well", sub=True),
    case("calibrate-response-readings", CAL + " --response --virtual --readings jaw_hinge=1536,2286,1502", 2,
         "--readings", "no readings with --response"),
    case("calibrate-response-rate", CAL + " --response --virtual --rate 0 --out {w}/c.toml", 2, "--rate = '0'"),
    case("calibrate-response-shipped", CAL + " --response --virtual", 1, "hinge-xm430.toml",
         "a shipped example rig: give --out FILE"),
    case("calibrate-response-telemetry-exists", CAL + " --response --virtual --out {w}/c.toml --telemetry "
         "{w}/existing.jsonl", 1, "existing.jsonl", "use --overwrite"),
    case("calibrate-response-joint", CAL + " --response --virtual --out {w}/c.toml --joint jaw", 2,
         "--joint = 'jaw'", "did you mean 'jaw_hinge'?"),
    # ---- tune ----
    case("tune-telemetry-missing", "tune {w}/nope.jsonl --rig {w}/rigs/good.toml", 1, "nope.jsonl", sub=True),
    case("tune-binary", "tune {w}/binary.jsonl --rig {w}/rigs/good.toml", 1, "binary.jsonl", "UTF-8 text"),
    case("tune-version", "tune {w}/version99.jsonl --rig {w}/rigs/good.toml", 1, "line 1.version = 99"),
    case("tune-rig-mismatch", TUNE + " --rig full-6dof --out {w}/x.toml", 1, "t.jsonl",
         "rig full-6dof has [1, 2, 3, 4, 5, 6]"),
    case("tune-shipped", TUNE + " --rig hinge-xm430", 1, "a shipped example rig: give --out FILE"),
    case("tune-joint", TUNE + " --rig {w}/rigs/good.toml --joint jaw", 2, "--joint = 'jaw'",
         "did you mean 'jaw_hinge'?"),
    case("tune-out-is-telemetry", TUNE + " --rig {w}/rigs/good.toml --out {w}/t.jsonl", 1,
         "a file other than the input"),
    case("tune-out-unwritable", TUNE + " --rig {w}/rigs/good.toml --out /proc/x.toml", 1, "a writable place"),
    case("tune-rig-lead", TUNE + " --rig {w}/rigs/lead-huge.toml", 1, "joints[0].response.lead_ms = 1000000.0",
         "<= 500 ms"),
    case("tune-rig-response-key", TUNE + " --rig {w}/rigs/response-key.toml", 1, "joints[0].response.lag_ms",
         "did you mean 'lead_ms'?"),
    case("tune-rig-folder", TUNE + " --rig {w}/folder", 1, "a rig file, not a folder"),
    case("run-rig-lead", "run --virtual --rig {w}/rigs/lead-huge.toml", 1, "joints[0].response.lead_ms"),
    # ---- virtual-bus ----
    case("bus-link-file", VB + " --link {w}/precious.txt", 1, "precious.txt", "it would be replaced", sub=True),
    case("bus-tcp-negative", VB + " --tcp -1", 2, "--tcp = '-1'"),
    case("bus-tcp-high", VB + " --tcp 70000", 2, "--tcp = '70000'"),
    case("bus-model-typo", "virtual-bus --servo 1:xm430-w35", 2, "did you mean 'xm430-w350'?"),
    case("bus-baud-servo", VB + " --baud 19200", 2, "servo 1 (xm430-w350) can be set to"),
    case("bus-baud-0", VB + " --baud 0", 2, "--baud = '0'"),
    case("bus-faults-servo", VB + " --faults lose=99@1s", 2, "servo 99"),
    case("bus-faults-probability", VB + " --faults drop=2", 2, "probability"),
    case("bus-fault-log-alone", VB + " --fault-log {w}/f.jsonl", 2, "--fault-log", "--faults as well"),
    case("bus-fault-log-unwritable", VB + " --faults drop=0.1 --fault-log /proc/f.jsonl", 1, "a writable place"),
    case("bus-fault-log-existing", VB + " --faults drop=0.1 --fault-log {w}/precious.txt", 1, "precious.txt",
         "--fault-log", "a new file (use --overwrite", sub=True),
    case("bus-fault-log-is-link", VB + " --faults drop=0.1 --link {w}/bus --fault-log {w}/bus", 1,
         "--fault-log = '{w}/bus'", "a file other than"),
    case("bus-duplicate", VB + " --servo 1:xl330-m288", 2, "each ID once"),
    case("bus-mixed", VB + " --servo 2:ax-12a", 2, "servos of one protocol"),
    case("bus-id", "virtual-bus --servo 300:xm430-w350", 2, "an ID from 0 to 252"),
    # ---- scan ----
    case("scan-port-missing", "scan --port {w}/no-such-port", 1, "an existing serial port", sub=True),
    case("scan-port-folder", "scan --port {w}/folder", 1, "this is a folder"),
    case("scan-latency", "scan --port /dev/null --latency-ms -1", 2, "--latency-ms = '-1'"),
    case("scan-ids", "scan --port /dev/null --ids 0-999", 2, "--ids = '0-999'"),
    case("scan-baud", "scan --port /dev/null --baud 7", 2, "--baud = '7'"),
    case("scan-baud-and-all", "scan --port /dev/null --baud 57600 --all-bauds", 2, "--baud or --all-bauds"),
    # ---- bench ----
    case("bench-skin-sizes", "bench skin --sizes 10", 2, "--sizes = '10'", sub=True),
    case("bench-skin-frames", "bench skin --frames 0", 2, "--frames = '0'"),
    case("bench-skin-solvers", "bench skin --solvers rk9", 2, "did you mean 'rk4'?"),
    case("bench-loop-rate", "bench loop --rate 0", 2, "--rate = '0'"),
    case("bench-loop-seconds", "bench loop --seconds -1", 2, "--seconds = '-1'"),
    case("bench-loop-baud", "bench loop --baud 7", 2, "--baud = '7'"),
    case("bench-loop-telemetry-dir", "bench loop --quick --telemetry-dir {w}/precious.txt", 1,
         "--telemetry-dir", "a folder (this is a file)"),
    case("bench-loop-rig", "bench loop --quick --rig {w}/folder", 1, "a rig file, not a folder"),
    case("bench-loop-servos-model", "bench loop --quick --servos 1:nope,2:xm430-w350", 2, "--servos",
         "a MODEL of animajaw profiles"),
    case("bench-loop-servos-form", "bench loop --quick --servos abc", 2, "--servos = 'abc'", "ID:MODEL"),
    case("bench-render-size", "bench render --size 0x0", 2, "--size = '0x0'"),
    case("bench-render-aa", "bench render --aa foo", 2, "--aa = 'foo'"),
    # ---- bake ----
    case("bake-nodes-0", "bake --nodes 0 --out {w}/b.npz", 2, "--nodes = '0'", ">= 300"),
    case("bake-samples-1", "bake --samples 1 --out {w}/b.npz", 2, "--samples = '1'", ">= 2"),
    case("bake-workers-0", "bake --workers 0 --out {w}/b.npz", 2, "--workers = '0'"),
    case("bake-mode", "bake --mode chew --out {w}/b.npz", 2, "--mode", "invalid choice: 'chew'"),
    case("bake-no-out", "bake --nodes 300", 2, "one of the arguments --out --cache is required"),
    case("bake-out-suffix", "bake --nodes 300 --out {w}/b.dat", 2, "--out", "ending in .npz"),
    case("bake-out-unwritable", "bake --nodes 300 --out /proc/b.npz", 1, "a writable place", sub=True),
    case("bake-scheduler-address", "bake --nodes 300 --scheduler somewhere --out {w}/b.npz", 2,
         "--scheduler = 'somewhere'", "tcp://"),
    case("bake-scheduler-and-workers", "bake --nodes 300 --scheduler tcp://127.0.0.1:9 --workers 2 "
         "--out {w}/b.npz", 2, "--workers", "no --scheduler"),
    case("bake-scheduler-unreachable", "bake --nodes 300 --samples 2 --scheduler tcp://127.0.0.1:9 "
         "--out {w}/b.npz", 1, "--scheduler tcp://127.0.0.1:9", "cannot reach"),
    case("bake-face-missing", "bake --face {w}/nope.obj --out {w}/b.npz", 1, "nope.obj"),
    case("bake-regions-alone", "bake --regions {w}/r.json --out {w}/b.npz", 2, "--regions", "--face as well"),
    # ---- the rest ----
    case("motions-extra", "motions extra", 2, "animajaw motions: error: unrecognized arguments: extra",
         "(see animajaw motions --help)"),
    case("bench-skin-extra", "bench skin --quick", 2, "animajaw bench skin: error: unrecognized arguments: "
         "--quick", "(see animajaw bench skin --help)"),
    case("unknown-command", "dance", 2, "invalid choice: 'dance'"),
]
