"""`jaxvo depth`: predict depth maps of an image or a directory of frames with a pretrained model.

Thin: parses flags, loads the model like `jaxvo adapt` (run directory or exported `.npz`), calls
`jaxvo.predict.write_depth_maps`, prints where the files went. How frames are grouped into the
DepthNet's windows: `jaxvo/predict.py` and the README.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def register(subparsers) -> None:
    """Adds the `depth` subparser; it sets `func=run`."""
    p = subparsers.add_parser(
        "depth",
        help="predict depth maps of images with a pretrained model",
        description="Run a pretrained model's DepthNet on one image or on a directory of frames "
        "(taken in name order as one sequence, so the ConvLSTM sees each frame's real history). "
        "Writes OUT/<stem>.npy (depth, the model's units: up to scale for a monocular model) "
        "and OUT/<stem>_disp.png (coloured disparity) per image.",
    )
    p.add_argument("--image", required=True, metavar="IMG|DIR", help="an image file, or a directory of frames in order")
    p.add_argument("--ckpt", required=True, metavar="RUN_DIR|FILE.npz",
                   help="run directory of `jaxvo pretrain`, or an exported .npz model (e.g. the shipped jaxvo/pretrained/*.npz)")
    p.add_argument("--out", type=Path, default=Path("out/depth"), metavar="OUT_DIR",
                   help="output directory (default out/depth)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Runs `jaxvo depth`; returns the exit code."""
    import json

    from jaxvo import model_io
    from jaxvo.predict import list_images, write_depth_maps
    from jaxvo.runtime import enable_compilation_cache

    files = list_images(args.image)  # before loading the model: a bad path fails fast
    enable_compilation_cache()
    pre = model_io.load(args.ckpt)
    summary = write_depth_maps(pre, files, args.out)
    summary["ckpt"] = str(args.ckpt)
    if args.json:
        print(json.dumps(summary))
    else:
        h, w = summary["model_size"]
        print(f"depth    : {summary['images']} image(s) at {h}x{w}, windows of {summary['window_len']} "
              f"({summary['ms_per_frame']:.1f} ms/frame with compile)")
        print(f"wrote    : {summary['out']}/<stem>.npy and <stem>_disp.png")
    return 0
