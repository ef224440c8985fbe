"""Resumable online adaptation: the state of a `jaxvo adapt` run, saved every K windows.

An adaptation output directory holds, besides the poses and metrics,

    OUT_DIR/state/config.json     the run's record: config, sequence, mode and model
    OUT_DIR/state/<windows>/state the `OnlineState` after that many windows, as a flat list of
                                  leaves: theta_t, optimizer state, stream state (F_i, ConvLSTM),
                                  the previous window D_i, the window and skip counters
    OUT_DIR/state/<windows>/host  JSON: the host side of the loop (`HostState`)

Saves are Orbax commits (a temporary directory renamed on success), so a run killed during a
save leaves the previous checkpoint intact. Online adaptation draws no random numbers (no
dropout, no sampling: the order of windows is the stream's), so the online state and the host
state are all there is: a resumed run's poses equal an uninterrupted run's bit for bit on CPU.
A resume with other settings is refused, naming the differing fields.
"""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import jax
import orbax.checkpoint as ocp

from jaxvo.records import check_compatible, write_record

STATE_DIR = "state"


@dataclasses.dataclass
class HostState:
    """What the host loop of `adapt_sequence` carries besides the device state.

    Attributes:
        windows: complete windows processed (the next window is `starts[windows]`).
        poses: poses written to the pose files (frame 0 included).
        last_rel: the last finite relative pose (4x4, row lists), used for a non-finite one.
        bad_poses: non-finite relative poses replaced so far.
        step_s, losses, update_norms, inner_norms, drifts: per-window values so far.
        gate_shut: windows whose update `adapt.gate` skipped so far (meta).
        wall_s: wall time of the earlier processes of this run.
        resumed_at: window counts at which the run was resumed.
        ground_up: the road attitude filter's world up (3 floats, `jaxvo.poses.ground.hold_attitude`),
            None before its first frame or when it is off.
    """

    windows: int = 0
    poses: int = 0
    last_rel: list = dataclasses.field(default_factory=lambda: [[float(i == j) for j in range(4)] for i in range(4)])
    bad_poses: int = 0
    step_s: list = dataclasses.field(default_factory=list)
    losses: list = dataclasses.field(default_factory=list)
    update_norms: list = dataclasses.field(default_factory=list)
    inner_norms: list = dataclasses.field(default_factory=list)
    drifts: list = dataclasses.field(default_factory=list)
    gate_shut: int = 0
    wall_s: float = 0.0
    resumed_at: list = dataclasses.field(default_factory=list)
    ground_up: list | None = None


class Checkpoints:
    """The online checkpoints of one output directory (`OUT_DIR/state`).

    Args:
        out_dir: the run's output directory.
        rec: the run's record (`jaxvo.records.record` plus the sequence and mode).
        every: save after every `every` windows; 0 never saves (and removes no old state unless
            a fresh run replaces it).
        resume: continue from the latest checkpoint; a fresh run removes the old state.

    Raises:
        ValueError: `resume` and the directory's record differs from `rec` (the fields named).
    """

    def __init__(self, out_dir, rec: dict, *, every: int, resume: bool):
        if every < 0:
            raise ValueError(f"checkpoint every {every} windows: expected 0 (never) or more")
        self.dir = Path(out_dir).absolute() / STATE_DIR
        self.every = every
        if resume:
            check_compatible(self.dir, rec)
        elif self.dir.exists():
            shutil.rmtree(self.dir)  # a fresh run: the old state belongs to poses it overwrites
        self.mngr = None
        if every or (resume and self.dir.is_dir()):
            self.dir.mkdir(parents=True, exist_ok=True)
            write_record(self.dir, rec)
            options = ocp.CheckpointManagerOptions(max_to_keep=2, create=True, enable_async_checkpointing=False)
            self.mngr = ocp.CheckpointManager(self.dir, options=options, item_names=("state", "host"))

    def latest(self, target):
        """`(state, HostState)` of the latest checkpoint, restored against `target`'s tree (the
        fresh online state, which fixes structure, shapes and dtypes), or `(None, None)`."""
        step = self.mngr.latest_step() if self.mngr is not None else None
        if step is None:
            return None, None
        leaves, treedef = jax.tree.flatten(target)
        abstract = {str(i): x for i, x in enumerate(leaves)}
        try:
            out = self.mngr.restore(step, args=ocp.args.Composite(state=ocp.args.StandardRestore(abstract),
                                                                  host=ocp.args.JsonRestore()))
        except (ValueError, KeyError, TypeError) as e:
            raise ValueError(f"{self.dir}/{step}: the online state does not match this model and mode "
                             f"({type(e).__name__}: {str(e).splitlines()[0][:300]})") from None
        state = jax.tree.unflatten(treedef, [out["state"][str(i)] for i in range(len(leaves))])
        return state, HostState(**out["host"])

    def maybe_save(self, state, host: HostState) -> bool:
        """Saves after every `every`-th window (before the next step donates `state`)."""
        if self.mngr is None or not self.every or host.windows % self.every:
            return False
        if host.windows in self.mngr.all_steps():
            return False
        leaves = {str(i): x for i, x in enumerate(jax.tree.leaves(state))}
        self.mngr.save(host.windows, args=ocp.args.Composite(state=ocp.args.StandardSave(leaves),
                                                             host=ocp.args.JsonSave(dataclasses.asdict(host))))
        self.mngr.wait_until_finished()
        return True

    def close(self) -> None:
        if self.mngr is not None:
            self.mngr.close()
