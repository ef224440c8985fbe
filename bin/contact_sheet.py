#!/usr/bin/env python
"""Renders a contact sheet of every synthetic preset: docs/img/presets.png.

Three frames (start, middle, end of a short sequence) per preset, one row each, labelled.
Usage: python bin/contact_sheet.py [--out docs/img/presets.png] [--frames 120] [--seed 0]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from jaxvo.data import synth

TILE = (96, 312)  # (H, W) of one thumbnail
LABEL = 20  # px of label band above each row


def row(name: str, frames: int, seed: int) -> np.ndarray:
    preset = synth.get_preset(name)
    size = preset.size if preset.layout == "tum" else (128, 416)
    plan = synth.make_plan(preset, preset.seqs[-1] if preset.layout == "kitti" else preset.seqs[0], frames=frames, size=size, seed=seed)
    thumbs = []
    for i in (0, frames // 2, frames - 1):
        rgb, _ = synth.render_frame(plan, i)
        h = TILE[0]
        w = int(round(rgb.shape[1] * h / rgb.shape[0]))
        t = cv2.resize(rgb, (w, h), interpolation=cv2.INTER_AREA)
        pad = np.full((h, TILE[1], 3), 255, np.uint8)
        pad[:, : min(w, TILE[1])] = t[:, : TILE[1]]
        thumbs.append(pad)
    strip = np.concatenate([np.concatenate([t, np.full((TILE[0], 4, 3), 255, np.uint8)], 1) for t in thumbs], 1)
    band = np.full((LABEL, strip.shape[1], 3), 255, np.uint8)
    text = f"{name}  ({preset.layout}, {preset.role}): {preset.description}"
    cv2.putText(band, text[:120], (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    return np.concatenate([band, strip], 0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent.parent / "docs" / "img" / "presets.png"))
    ap.add_argument("--frames", type=int, default=120)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    sheet = np.concatenate([row(n, args.frames, args.seed) for n in synth.PRESETS], 0)
    cv2.imwrite(args.out, sheet[..., ::-1], [cv2.IMWRITE_PNG_COMPRESSION, 9])
    print(f"{args.out}: {sheet.shape[1]}x{sheet.shape[0]}")


if __name__ == "__main__":
    main()
