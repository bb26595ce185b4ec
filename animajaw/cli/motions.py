"""``animajaw motions``: list the registered motions with their parameters, and the motion
files shipped in sim/motions and sim/scenes."""

from __future__ import annotations

from animajaw.cli.args import plain

from animajaw.motions.registry import MOTIONS
from animajaw.resources import data_dir


def register(sub) -> None:
    parser = sub.add_parser("motions", help="list the motions and their parameters",
                            description=plain(__doc__))
    parser.set_defaults(func=run)


def run(args) -> int:
    for motion in MOTIONS.values():
        print(f"{motion.name}: {motion.summary}")
        for p in motion.params:
            unit = f" {p.unit}" if p.unit else ""
            print(f"    {p.name} = {p.default}{unit}  ({p.help})")
    sim = data_dir("sim")
    files = sorted((sim / "motions").glob("*")) + sorted((sim / "scenes").glob("*.toml"))
    if files:
        print("files (keyframes .toml, Rhubarb .tsv/.json, scenes):")
        for f in files:
            print(f"    {f.relative_to(sim)}")
    print("also: any WAV file (speech from audio), a Rhubarb TSV/JSON file, a scene file; and for "
          "animajaw run, mic: the jaw from a live microphone")
    return 0
