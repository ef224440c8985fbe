"""Can the PoseNet learn each motion axis at all? Trains the network on the renderer's true
relative poses (supervised, no view synthesis) and reports the per-axis correlation on an
unseen sequence (issue 12's diagnosis: the self-supervised PoseNet tracks pitch and roll, not
yaw or speed).

    python experiments/pose_supervised.py --config mini --steps 1500
    python experiments/pose_supervised.py --config mini --steps 1500 --set model.conv_lstm=false

The loss is the mean squared error between the heads' raw output (before `model.pose_scale`)
and the true pose vector `(rx, ry, rz, tx, ty, tz)` of every pair, standardised per axis over
the training windows, so that every axis weighs the same and the output scale does not matter. The DepthNet runs (its disparity is a PoseNet input) and is trained
through that input only. If an axis is not learned here, the architecture cannot see it; if it
is, the self-supervised training fails to teach it.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", default="mini")
    p.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE")
    p.add_argument("--steps", type=int, default=1500)
    p.add_argument("--batch", type=int, default=8)
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--train-seqs", default="00,01,02,03")
    p.add_argument("--frames", type=int, default=300)
    p.add_argument("--test", default="09")
    p.add_argument("--preset", default="town_sunny")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()

    import jax
    import jax.numpy as jnp
    import optax

    from jaxvo import config
    from jaxvo.data import load_window
    from jaxvo.data.synth import open_synth
    from jaxvo.geometry import matrix_to_euler
    from jaxvo.nets import model
    from jaxvo.nets.statistics import stream_stats
    from jaxvo.poses.se3 import relative_poses

    cfg = config.override(config.load_config(args.config), args.set)
    m = cfg.model
    n = m.window_len
    size = (m.height, m.width)

    def windows(seq_name: str):
        seq = open_synth(args.preset, seq_name, frames=args.frames, size=size, seed=0)
        rel = relative_poses(seq.gt_poses)
        euler = np.asarray(jax.vmap(matrix_to_euler)(jnp.asarray(rel[:, :3, :3])))
        vec = np.concatenate([euler, rel[:, :3, 3]], axis=1)  # (T - 1, 6)
        frames = np.stack([load_window(seq, [i], size)["images"][0] for i in range(seq.num_frames)])
        starts = np.arange(seq.num_frames - n + 1)
        return frames[starts[:, None] + np.arange(n)], vec[starts[:, None] + np.arange(n - 1)]

    parts = [windows(s) for s in args.train_seqs.split(",")]
    x_train = np.concatenate([a for a, _ in parts])
    y_train = np.concatenate([b for _, b in parts])
    x_test, y_test = windows(args.test)
    std = y_train.reshape(-1, 6).std(0)

    graphdef, params, source = model.init(jax.random.key(args.seed), m)
    opt = optax.adam(args.lr)
    opt_state = opt.init(params)

    def predict(params, x):
        carry = model.init_carry(m, x.shape[0])
        out, _, _ = model.apply(graphdef, params, stream_stats(source, x.shape[0]), x, carry, beta=1.0,
                                downsample=m.input_downsample)
        return out["pose"]

    mean = y_train.reshape(-1, 6).mean(0)

    def loss(params, x, y):  # the raw head output (before model.pose_scale) against standardised truth
        return jnp.mean(jnp.square(predict(params, x) / m.pose_scale - (y - mean) / std))

    @jax.jit
    def step(params, opt_state, x, y):
        value, g = jax.value_and_grad(loss)(params, x, y)
        updates, opt_state = opt.update(g, opt_state, params)
        return optax.apply_updates(params, updates), opt_state, value

    rng = np.random.default_rng(args.seed)
    t0 = time.time()
    for i in range(args.steps):
        idx = rng.integers(0, len(x_train), args.batch)
        params, opt_state, value = step(params, opt_state, jnp.asarray(x_train[idx]), jnp.asarray(y_train[idx]))
        if i % 250 == 0 or i == args.steps - 1:
            print(f"step {i} loss {float(value):.3f} ({time.time() - t0:.0f} s)", flush=True)

    pred_fn = jax.jit(predict)
    pred = np.concatenate([np.asarray(pred_fn(params, jnp.asarray(x_test[i:i + 16]))) for i in range(0, len(x_test), 16)])
    pred, truth = pred.reshape(-1, 6), y_test.reshape(-1, 6)
    names = ("rx (pitch)", "ry (yaw)", "rz (roll)", "tx", "ty", "tz")
    rows = {k: {"corr": float(np.corrcoef(pred[:, j], truth[:, j])[0, 1]),
                "truth_std": float(truth[:, j].std()), "pred_std": float(pred[:, j].std())} for j, k in enumerate(names)}
    print(json.dumps({"config": args.config, "set": args.set, "steps": args.steps, "test": f"{args.preset}/{args.test}",
                      "train_loss": float(value), "rows": rows}))


if __name__ == "__main__":
    main()
