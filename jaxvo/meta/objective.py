"""Online learning objectives: the naive loss (Eq. 2) and the online meta-objective (Eq. 3).

    naive:  theta_{i+1} = theta_i - alpha grad L(theta_i, D_i)                         (Eq. 2)
    meta:   min_theta  L(theta - alpha grad L(theta, D_i), D_{i+1})                    (Eq. 3)

The stream state (feature statistics, ConvLSTM carry) flows in order: the inner loss on `D_i`
starts from the state before `D_i` and hands its state to the outer loss on `D_{i+1}`. The
exact meta-gradient differentiates through the inner gradient and through that state; the
first-order one stops the gradient at both, so it equals `grad L(theta', D_{i+1})` at the
adapted parameters `theta'` (first-order MAML).
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp

from jaxvo.meta.task import StreamState, Task, task_loss


def naive_loss(params, state: StreamState, d_i: dict, task: Task):
    """`L(theta, D_i)` (Eq. 2): the plain self-supervised loss of the current window."""
    return task_loss(params, state, d_i, task)


def _inner_update(params, state, d_i, alpha, task: Task, stop: bool = False):
    """`theta' = theta - alpha grad L(theta, D_i)`, with the inner loss and its aux.

    With `stop` the inner gradient and the state handed on are constants (first-order MAML).
    """
    (inner_loss, inner_aux), g = jax.value_and_grad(task_loss, has_aux=True)(params, state, d_i, task)
    if stop:
        g = jax.lax.stop_gradient(g)
        inner_aux = {**inner_aux, "state": jax.lax.stop_gradient(inner_aux["state"])}
    return jax.tree.map(lambda p, gi: p - alpha * gi, params, g), (inner_loss, inner_aux)


@functools.partial(jax.custom_vjp, nondiff_argnums=(4,))
def _inner_update_hvp(params, state, d_i, alpha, task: Task):
    """`_inner_update` whose derivative uses reverse-over-forward Hessian-vector products.

    Mathematically the same derivative as differentiating `_inner_update` directly
    (`d theta' / d theta = I - alpha H`, H symmetric), but a different program: on XLA:CPU
    (jax 0.10.2) the reverse-over-reverse program of the full network is miscompiled (see
    tests/meta/test_objective.py). Cotangents flow to `params` only: stream state, data and
    alpha are treated as constants of the meta-gradient.
    """
    return _inner_update(params, state, d_i, alpha, task)


def _inner_update_fwd(params, state, d_i, alpha, task):
    return _inner_update(params, state, d_i, alpha, task), (params, state, d_i, alpha)


def _inner_update_bwd(task, res, cts):
    params, state, d_i, alpha = res
    ct_adapted, ct_inner = cts
    loss_fn = lambda p: task_loss(p, state, d_i, task)

    def slope_and_outputs(p):
        """`(<grad L(p), u>, (L(p), aux(p)))`: the loss's slope along `u` (forward mode), and its outputs."""
        outputs, (slope, _) = jax.jvp(loss_fn, (p,), (ct_adapted,))
        return slope, outputs

    # One reverse pass over the forward-mode program gives both terms: the gradient of the
    # slope is H u, the outputs' cotangents give the direct term J^T ct_inner (the inner loss
    # and aux: state, poses, ...). Reverse over forward; reverse over reverse is miscompiled.
    _, vjp = jax.vjp(slope_and_outputs, params)
    (second_order_and_direct,) = vjp((-alpha * jnp.ones_like(ct_inner[0]), ct_inner))
    ct_params = jax.tree.map(lambda u, h: u + h, ct_adapted, second_order_and_direct)
    zeros = lambda t: jax.tree.map(jnp.zeros_like, t)
    return ct_params, zeros(state), zeros(d_i), jnp.zeros_like(alpha)


_inner_update_hvp.defvjp(_inner_update_fwd, _inner_update_bwd)


def inner_update(params, state, d_i, task: Task, *, alpha, first_order: bool = False):
    """`theta' = theta - alpha grad L(theta, D_i)` -> `(theta', (inner_loss, inner_aux))`.

    Both readings are the one `_inner_update`: the exact one differentiates through the inner
    gradient and the state handed on (by Hessian-vector products, `_inner_update_hvp`: the
    reason is there); the first-order one treats both as constants.
    """
    if first_order:
        return _inner_update(params, state, d_i, alpha, task, stop=True)
    return _inner_update_hvp(params, state, d_i, jnp.asarray(alpha), task)


def meta_loss(params, state: StreamState, d_i: dict, d_next: dict, task: Task, *, alpha,
              first_order: bool = False):
    """`L(theta - alpha grad L(theta, D_i), D_{i+1})` (Eq. 3).

    Args:
        params: theta.
        state: stream state before `D_i`.
        d_i: window `D_i` (`images` `(B, N, H, W, 3)`, `K` `(B, 3, 3)`).
        d_next: window `D_{i+1}`, the same shapes.
        task: the network and static settings of `task_loss`.
        alpha: inner learning rate (paper: 1e-4).
        first_order: stop the gradient through the inner gradient and the carried state.

    Returns:
        `(outer_loss, aux)`; aux holds `inner_loss`, `inner` and `outer` task aux (each with
        its `state`, `pose`, `depth`, ...), and `adapted` parameters theta'.
    """
    adapted, (inner_loss, inner_aux) = inner_update(params, state, d_i, task, alpha=alpha, first_order=first_order)
    outer_loss, outer_aux = task_loss(adapted, inner_aux["state"], d_next, task)
    return outer_loss, {"inner_loss": inner_loss, "inner": inner_aux, "outer": outer_aux, "adapted": adapted}


def meta_value_and_grad(params, state, d_i, d_next, task: Task, *, alpha, first_order: bool = False,
                        scan: bool = False):
    """`(outer_loss, aux), grad_theta` of `meta_loss` (exact or first-order by `first_order`).

    The first-order gradient is `grad L(theta', D_{i+1})` at `theta' = theta - alpha grad L(theta,
    D_i)`: the same loss-and-gradient twice. With `scan` it runs as a two-step `lax.scan` over
    `(D_i, D_{i+1})` whose body XLA compiles once: at `mini`, 23 % less compile time (33.4 ->
    25.9 s, fewer kernels) for a 9-13 % slower step (the two passes no longer overlap), the trade
    online adaptation takes for a faster cold start (benchmarks/RESULTS.md). Both give
    `jax.grad(meta_loss)`'s value (tests/meta). `scan` is ignored for the exact gradient.
    """
    if first_order and scan:
        return _first_order_value_and_grad(params, state, d_i, d_next, task, alpha)
    fn = functools.partial(meta_loss, task=task, alpha=alpha, first_order=first_order)
    return jax.value_and_grad(fn, has_aux=True)(params, state, d_i, d_next)


def _first_order_value_and_grad(params, state, d_i, d_next, task: Task, alpha):
    """`meta_value_and_grad(..., first_order=True, scan=True)` (same outputs), as a scan over the windows.

    The gradient and the parameters each iteration started from ride in the carry, so after
    the second iteration it holds `grad L(theta', D_{i+1})` and theta' itself; only the losses
    and aux are stacked. Stacking the gradients as well costs a dynamic-update-slice per
    parameter in the body and a slice per parameter after it (benchmarks/RESULTS.md, "Fewer
    kernels").
    """
    grad_fn = jax.value_and_grad(task_loss, has_aux=True)

    def step(carry, window):  # one `theta <- theta - alpha grad L(theta, D)`, state handed on
        p, s, _, _ = carry
        (loss, aux), g = grad_fn(p, s, window, task)
        return (jax.tree.map(lambda x, gx: x - alpha * gx, p, g), aux["state"], p, g), (loss, aux)

    windows = jax.tree.map(lambda a, b: jnp.stack([a, b]), d_i, d_next)
    zeros = jax.tree.map(jnp.zeros_like, params)
    (_, _, adapted, outer_g), (losses, auxes) = jax.lax.scan(step, (params, state, params, zeros), windows)
    (inner_loss, inner_aux), (outer_loss, outer_aux) = (jax.tree.map(lambda x: x[k], (losses, auxes)) for k in (0, 1))
    return (outer_loss, {"inner_loss": inner_loss, "inner": inner_aux, "outer": outer_aux, "adapted": adapted}), outer_g


def naive_value_and_grad(params, state, d_i, task: Task):
    """`(loss, aux), grad_theta` of `naive_loss`."""
    return jax.value_and_grad(naive_loss, has_aux=True)(params, state, d_i, task)
