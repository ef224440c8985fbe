"""How much of the image monodepth2's auto-mask keeps at the true geometry, per resolution.

For pairs `(t, t + 1)` of a rendered sequence, frame t is warped into t + 1 with the renderer's
true depth of t + 1 and true relative pose, and `jaxvo.losses.reprojection.auto_mask` says where
the warped frame beats the unwarped one (the pixels auto-masking keeps). Sky pixels (no depth)
are put at 1 km. Issue 12's reading of why `loss.automask=True` collapses the translation at
32x96 (jaxvo/pretrained/README.md, "The peers' photometric switches"):

    python experiments/automask_probe.py --preset town_sunny --seq 00
"""

from __future__ import annotations

import argparse

import numpy as np


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--preset", default="town_sunny", help="synthetic preset (default town_sunny)")
    p.add_argument("--seq", default="00")
    p.add_argument("--frames", type=int, default=120, help="frames rendered (default 120)")
    p.add_argument("--every", type=int, default=10, help="frames between pairs (default 10)")
    p.add_argument("--sizes", default="32x96,64x208,128x416", help="HxW sizes, comma-separated")
    args = p.parse_args()

    import jax.numpy as jnp

    from jaxvo.data import load_window
    from jaxvo.data.synth import open_synth
    from jaxvo.geometry import inverse_warp
    from jaxvo.losses.reprojection import auto_mask
    from jaxvo.poses.se3 import relative_poses

    for size in args.sizes.split(","):
        h, w = (int(v) for v in size.split("x"))
        seq = open_synth(args.preset, args.seq, frames=args.frames, size=(h, w), seed=0)
        rel = relative_poses(seq.gt_poses)  # T_{t <- t+1}
        kept, kept_depth = [], []
        for t in range(0, seq.num_frames - 1, args.every):
            win = load_window(seq, np.array([t, t + 1]), (h, w))
            images, K = jnp.asarray(win["images"]), jnp.asarray(win["K"])[None]  # (2, h, w, 3), (1, 3, 3)
            depth = np.asarray(seq.load_depth(t + 1), np.float32)
            sky = depth <= 0
            warped, valid = inverse_warp(images[None, 0], jnp.asarray(np.where(sky, 1000.0, depth))[None, ..., None],
                                         jnp.asarray(rel[t], jnp.float32)[None], K)
            keep = np.asarray(auto_mask(images[None, 1], warped, images[None, 0]))[0, ..., 0] > 0
            in_view = np.asarray(valid)[0, ..., 0] > 0
            kept.append(keep[in_view].mean())
            kept_depth.append(keep[in_view & ~sky].mean())
        print(f"{args.preset}/{args.seq} {h}x{w}: the true geometry beats the unwarped frame on {np.mean(kept):.2f} "
              f"of in-view pixels, {np.mean(kept_depth):.2f} of those with depth ({len(kept)} pairs)", flush=True)


if __name__ == "__main__":
    main()
