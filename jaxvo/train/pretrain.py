"""Pretraining: the jitted train step (Eq. 3 or the standard loss) and the resumable loop.

Each batch element is a fresh stream on the source domain: a window of `N + s` frames is split
into `D_i = frames[:N]` and `D_{i+1} = frames[s:s + N]` (`s = train_stride(cfg)`; the default
`train.stride = 0` is `s = N - 1`: the two windows share one frame and no pair, so the inner
and outer losses see different pairs), the stream starts from
`F_0 = F_s` and a zero ConvLSTM state, and the step minimises

    meta:      L(theta - alpha grad L(theta, D_i), D_{i+1})        (Eq. 3, exact or first-order)
    standard:  L(theta, D_i)                                        (the ablation's "Standard")

with `beta = 1` (plain LayerNorm; section 4.3 collects `F_s` on the source domain), while the
statistics observed on `D_i` update `F_s` by an EMA. A non-finite loss or gradient skips the
update (parameters, optimizer state and `F_s` kept) and is reported as `skipped`.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import chex
import jax
import jax.numpy as jnp
import optax

from jaxvo import data, records
from jaxvo.classical.correspondences import with_matches
from jaxvo.data.augment import augmented
from jaxvo.config import Config, train_stride
from jaxvo.meta import Task, initial_state, meta_value_and_grad, naive_value_and_grad
from jaxvo.modes import OBJECTIVES
from jaxvo.nets.statistics import update_source
from jaxvo.train import checkpoint, optim, parallel
from jaxvo.train import state as state_lib
from jaxvo.train.logging import Progress
from jaxvo.train.state import TrainState



def step_config(cfg: Config) -> Config:
    """`cfg` without the loop-only fields, so runs differing only in those share one compile."""
    augmentation = {f.name: 0.0 for f in dataclasses.fields(cfg.train) if f.name.startswith("aug_")}  # host-side
    train = dataclasses.replace(cfg.train, steps=0, checkpoint_every=0, seed=0, init="", val_every=0, val_seq="", val_frames=0,
                                **augmentation)
    return dataclasses.replace(cfg, train=train, adapt=type(cfg.adapt)(), data=type(cfg.data)(), name="")


def split_window(batch: dict, cfg: Config) -> tuple[dict, dict]:
    """`(D_i, D_{i+1})` from `images` `(B, N + stride, H, W, 3)` and `K` `(B, 3, 3)` (and the
    pairs' `matches` `(B, N + stride - 1, M, 4)` / `match_weight` when the batch has them)."""
    n, s = cfg.model.window_len, train_stride(cfg)
    images = batch["images"]
    chex.assert_rank(images, 5)
    chex.assert_axis_dimension(images, 1, n + s)
    d_i, d_next = {"images": images[:, :n], "K": batch["K"]}, {"images": images[:, s:s + n], "K": batch["K"]}
    for key in ("matches", "match_weight"):
        if key in batch:
            d_i[key], d_next[key] = batch[key][:, :n - 1], batch[key][:, s:s + n - 1]
    return d_i, d_next


def step_fn(state: TrainState, batch: dict, *, cfg: Config, graphdef) -> tuple[TrainState, dict]:
    """One pretraining step (pure; `train_step` is its jitted form).

    Args:
        state: the train state.
        batch: `images` `(B, N + stride, H, W, 3)` in [0, 1], `K` `(B, 3, 3)` at that size.
        cfg: configuration (static).
        graphdef: network structure (static).

    Returns:
        `(state, metrics)`; metrics: `loss` (outer loss for meta), `inner_loss` (meta only),
        `grad_norm`, `lr`, `alpha`, `skipped` (1 when the update was dropped as non-finite).
    """
    if cfg.train.objective not in OBJECTIVES:
        raise ValueError(f"train.objective={cfg.train.objective!r}: expected one of {OBJECTIVES}")
    d_i, d_next = split_window(batch, cfg)
    stream = initial_state(state.source_stats, cfg, d_i["images"].shape[0])
    alpha = optim.inner_lr(cfg, state.step)
    task = Task.bind(graphdef, cfg, beta=1.0, carry_index=min(train_stride(cfg), cfg.model.window_len) - 1)
    metrics = {}
    if cfg.train.objective == "meta":
        (loss, aux), grads = meta_value_and_grad(state.params, stream, d_i, d_next, task, alpha=alpha,
                                                 first_order=cfg.meta.first_order)
        observed = aux["inner"]["observed"]
        metrics["inner_loss"] = aux["inner_loss"]
    else:
        (loss, aux), grads = naive_value_and_grad(state.params, stream, d_i, task)
        observed = aux["observed"]

    optimizer = optim.pretrain_optimizer(cfg)
    updates, opt_state = optimizer.update(grads, state.opt_state, state.params)
    params = optax.apply_updates(state.params, updates)
    # Only layers that ran update F_s (MaskNet's do not with `loss.use_mask=False`).
    source_stats = update_source(state.source_stats, observed, cfg.meta.source_momentum)

    grad_norm = optax.tree.norm(grads)
    ok = jnp.isfinite(loss) & jnp.isfinite(grad_norm)
    keep = lambda new, old: jax.tree.map(lambda a, b: jnp.where(ok, a, b), new, old)
    new_state = TrainState(
        params=keep(params, state.params),
        opt_state=keep(opt_state, state.opt_state),
        source_stats=keep(source_stats, state.source_stats),
        step=state.step + 1,
        key=state.key,  # nothing in the step is random; fold_in(key, step) where that changes
    )
    metrics.update(loss=loss, grad_norm=grad_norm, lr=optim.outer_lr(cfg, state.step), alpha=alpha,
                   skipped=jnp.logical_not(ok).astype(jnp.int32))
    return new_state, metrics


# The one jit site of pretraining; shardings come from the (committed) inputs.
train_step = jax.jit(step_fn, static_argnames=("cfg", "graphdef"), donate_argnums=0)


def source_sequences(cfg: Config, *, data_root=None, seqs=None, progress: bool = False):
    """The source-domain sequences and the data record of a run.

    With `data_root`, opens `seqs` (default 00-08) there; without, renders `cfg.data`: the
    sequences `data.source_seqs` of the preset `data.source` at the model's size, with
    `data.source_frames` frames each (cached; `tiny` 2 x 40, `cpu` 9 x 100, `mini` 9 x 200, the
    preset's 9 x 500 for `paper`).

    Returns:
        `(sequences, record)`, record `{'root', 'seqs'}` as stored in `config.json`.
    """
    from jaxvo.data.synth import ensure_dataset
    from jaxvo.data.synth.presets import SOURCE_SEQS

    size = (cfg.model.height, cfg.model.width)
    if data_root is None:
        d = cfg.data
        seqs = list(seqs or d.source_seqs)
        root = ensure_dataset(d.source, seqs=seqs, frames=d.source_frames or None, size=size, seed=d.seed,
                              progress=progress)
        rec_root = f"synth:{Path(root).name}"
    else:
        seqs = list(seqs or SOURCE_SEQS)
        root = Path(data_root)
        if not root.exists():
            raise FileNotFoundError(f"--data {data_root}: no such directory")
        rec_root = str(root.absolute())
    return [data.open_sequence(s, data_root=root) for s in seqs], {"root": rec_root, "seqs": seqs}


def _validator(cfg: Config, graphdef, run_dir: Path, progress: bool):
    """`validate(step, state, log)`: runs jaxvo/train/validate.py's check, logs and plots it."""
    from jaxvo.train import validate as val

    validator = val.Validator(cfg, graphdef, val.validation_sequence(cfg, progress=progress), run_dir / "val")

    def run(i: int, state: TrainState, log: Progress) -> None:
        params, stats = jax.device_get((state.params, state.source_stats))
        result = validator(params, stats)
        log.log_row({"step": i, "val": result})
        val.plot_curve(run_dir)

    return run


def pretrain(cfg: Config, run_dir, *, data_root=None, seqs=None, progress: bool = True, step=None) -> TrainState:
    """Pretrains (or resumes pretraining) into `run_dir` until `cfg.train.steps`.

    Writes `config.json`, `metrics.jsonl` and Orbax checkpoints every `train.checkpoint_every`
    steps and at the end; with `train.val_every`, validation rows in `metrics.jsonl` and
    `val_curve.png` (jaxvo/train/validate.py). An existing run directory resumes from its latest checkpoint, data
    order included, so a resumed run reaches the parameters of an uninterrupted one.

    Args:
        cfg: configuration (`train.steps` is the total, counting steps already taken).
        run_dir: run directory (created; resumed when it holds checkpoints).
        data_root: KITTI odometry root, or None for the synthetic source domain.
        seqs: sequence ids (default: see `source_sequences`).
        progress: show the progress bar.
        step: the jitted step, `train_step` by default (tests pass one that counts traces).

    Returns:
        the final TrainState (replicated over the mesh).

    Raises:
        ValueError: the run directory holds a run of a different config or data.
    """
    parallel.maybe_initialize_distributed()
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    seq_list, data_rec = source_sequences(cfg, data_root=data_root, seqs=seqs, progress=progress)
    rec = records.record(cfg, data_rec)
    records.check_compatible(run_dir, rec)
    if jax.process_index() == 0:
        records.write_record(run_dir, rec)

    mesh = parallel.make_mesh()
    local_b = parallel.local_batch_size(cfg.train.batch_size, mesh)
    scfg = step_config(cfg)
    step = step or train_step
    mngr = checkpoint.manager(run_dir)
    try:
        graphdef, target = state_lib.abstract(cfg)
        if mngr.latest_step() is not None:
            state = checkpoint.restore(mngr, target, sharding=parallel.replicated(mesh))
        else:
            state = state_lib.create(cfg)[1]
            if cfg.train.init:
                state = state_lib.warm_start(state, cfg.train.init)
            state = parallel.replicate(state, mesh)
        start, total = int(state.step), cfg.train.steps
        if start >= total:
            return state
        seed = cfg.train.seed if jax.process_count() == 1 else cfg.train.seed * 4096 + jax.process_index()
        batches = data.random_windows(seq_list, cfg.model.window_len + train_stride(cfg),
                                      size=(cfg.model.height, cfg.model.width), batch_size=local_b,
                                      seed=seed, skip_batches=start)
        t = cfg.train
        batches = augmented(batches, seed=seed, start=start, jitter_strength=t.aug_jitter, flip_prob=t.aug_flip,
                            reverse_prob=t.aug_reverse, crop_scale=t.aug_crop, colour=t.aug_colour,
                            drift=t.aug_drift, noise=t.aug_noise)
        if cfg.loss.lambda_e > 0:
            batches = with_matches(batches, cfg.loss.epipolar_matches)
        every = max(cfg.train.checkpoint_every, 1)
        validate = _validator(cfg, graphdef, run_dir, progress) if cfg.train.val_every and jax.process_index() == 0 else None
        with data.prefetch(batches) as it, Progress(run_dir, start=start, total=total,
                                                    show=progress and jax.process_index() == 0,
                                                    write=jax.process_index() == 0) as log:
            for i in range(start + 1, total + 1):
                waited = time.perf_counter()
                batch = next(it)  # the step idles while the prefetcher has no batch ready
                waited = time.perf_counter() - waited
                state, metrics = step(state, parallel.shard_batch(batch, mesh), cfg=scfg, graphdef=graphdef)
                log.log(i, {**jax.device_get(metrics), "data_wait_s": waited})
                if i % every == 0 or i == total:
                    checkpoint.save(mngr, state, rec)
                if validate is not None and (i % cfg.train.val_every == 0 or i == total):
                    validate(i, state, log)
        return state
    finally:
        mngr.close()
