#!/usr/bin/env python3
"""The README's figure like the paper's Fig. 5: the lab_cloth scene through the robot's head camera
(both views of the standing head scan), the shipped model's most likely material and its friction
quantile image (white μ = 0, black μ = 1), beside the true labels.

Usage: python tools/make_fig5.py [--scenario scenarios/lab_cloth.yaml] [--input-size 320x176]
       [--out doc/fig5_lab_cloth.png]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from friction_walk.paths import DEFAULT_MODEL, PACKAGE_ROOT
from friction_walk.perception.figures import plot_examples
from friction_walk.perception.pipeline import FrictionPerception, PerceptionParams
from friction_walk.scenario import load_scenario
from friction_walk.sim.world import SimWorld


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default=str(PACKAGE_ROOT / "scenarios" / "lab_cloth.yaml"))
    parser.add_argument("--model", default=str(DEFAULT_MODEL))
    parser.add_argument("--input-size", default="320x176", help="WxH SegNet runs at")
    parser.add_argument("--out", default=str(PACKAGE_ROOT / "doc" / "fig5_lab_cloth.png"))
    args = parser.parse_args()
    w, h = (int(v) for v in args.input_size.split("x"))
    perception = FrictionPerception(args.model, PerceptionParams(input_size=(w, h)))
    world = SimWorld.build(load_scenario(args.scenario))
    try:
        images, labels, quantiles, truths = [], [], [], []
        for _, _, frame in world.head_scan():
            fr = perception.segment(frame.rgb)
            images.append(frame.rgb)
            labels.append(fr.labels)
            quantiles.append(fr.friction_quantile)
            truths.append(world.label_image(frame.segmentation))
    finally:
        world.close()
    print(plot_examples(images, labels, quantiles, Path(args.out), truths, perception.params.eta))


if __name__ == "__main__":
    main()
