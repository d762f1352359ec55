#!/usr/bin/python3
"""Adds the classic architectural scenes, each with a camera inside it, to an experiment.

  with_interiors.py CONFIG.json SCENES_DIR OUT.json

Writes CONFIG with the scenes of SCENES_DIR that exist (conference, sibenik, sponza,
classroom .obj) put before its own, and an experiment `camera` placing each inside its
room, looking down the long axis: every primary ray hits something (the hit fractions
were measured when these were chosen). The scenes are read in place, never copied.
Used by scripts/metric_study.sh and scripts/bench_presplit.sh; scripts/bench_layouts.py
takes the same eyes.
"""
import json
import os
import sys

CAMERAS = {
    "conference": "eye=1500,300,-200,target=-800,200,-300,fov=60",
    "sibenik": "eye=-17,-11,0,target=10,-6,0,fov=70",
    "sponza": "eye=-13,3,0,target=13,4,0,fov=70",
    "classroom": "eye=0,1.5,8,target=0,1.2,-10,fov=70",
}


def main():
    config, scenes_dir, dest = sys.argv[1:]
    e = json.load(open(config))
    found = {n: os.path.join(scenes_dir, n + ".obj") for n in CAMERAS
             if os.path.isfile(os.path.join(scenes_dir, n + ".obj"))}
    e["scenes"] = list(found.values()) + e["scenes"]
    e["camera"] = {path: CAMERAS[n] for n, path in found.items()}
    with open(dest, "w") as f:
        json.dump(e, f, indent=2)


if __name__ == "__main__":
    main()
