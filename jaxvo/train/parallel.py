"""Device placement for pretraining: a `Mesh` over the batch axis, parameters replicated.

The only place where arrays meet devices. Data parallelism is `jit` over `NamedSharding`s
(never `pmap`): the train state is replicated (`P()`), each batch is split along its leading
axis (`P('data')`), and XLA inserts the gradient all-reduce. On several hosts every process
loads its own share of the batch; `jax.distributed.initialize()` runs first when its
environment is set (`JAX_COORDINATOR_ADDRESS`, optionally `JAX_NUM_PROCESSES`, `JAX_PROCESS_ID`).
"""

from __future__ import annotations

import os

import jax
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec as P

AXIS = "data"
_ENV = ("JAX_COORDINATOR_ADDRESS", "JAX_NUM_PROCESSES", "JAX_PROCESS_ID")


def maybe_initialize_distributed(environ=None) -> bool:
    """Calls `jax.distributed.initialize()` when `JAX_COORDINATOR_ADDRESS` is set; True if it did."""
    env = os.environ if environ is None else environ
    if not env.get("JAX_COORDINATOR_ADDRESS"):
        return False
    if jax.distributed.is_initialized():
        return True
    num = env.get("JAX_NUM_PROCESSES")
    pid = env.get("JAX_PROCESS_ID")
    jax.distributed.initialize(
        coordinator_address=env["JAX_COORDINATOR_ADDRESS"],
        num_processes=int(num) if num else None,
        process_id=int(pid) if pid else None,
    )
    return True


def make_mesh(devices=None) -> Mesh:
    """A 1-D mesh `('data',)` over `devices` (default: every device of every process)."""
    return Mesh(np.asarray(devices if devices is not None else jax.devices()), (AXIS,))


def replicated(mesh: Mesh) -> NamedSharding:
    """Sharding of the train state: a full copy on every device."""
    return NamedSharding(mesh, P())


def batch_sharded(mesh: Mesh) -> NamedSharding:
    """Sharding of a batch: its leading (B) axis split over the mesh."""
    return NamedSharding(mesh, P(AXIS))


def local_batch_size(batch_size: int, mesh: Mesh) -> int:
    """Windows this process loads per step; checks that B splits evenly over devices and hosts."""
    n = mesh.devices.size
    if batch_size % n:
        raise ValueError(f"train.batch_size={batch_size} must be a multiple of the {n} devices")
    return batch_size // jax.process_count()


def replicate(tree, mesh: Mesh):
    """Places a pytree (the train state) replicated on every device of `mesh`."""
    return jax.device_put(tree, replicated(mesh))


def shard_batch(batch: dict, mesh: Mesh) -> dict:
    """`{images, K}` (and `matches`, `match_weight` when present) of this process's NumPy batch
    as global arrays split over `('data',)`."""
    sharding = batch_sharded(mesh)
    keys = [k for k in ("images", "K", "matches", "match_weight") if k in batch]
    return {k: jax.make_array_from_process_local_data(sharding, np.asarray(batch[k])) for k in keys}
