"""The four benchmarked steps in PyTorch, built like jaxvo's (jaxvo.meta.objective) with torch.func.

    forward           L(theta, D_i)                                  no gradient
    train             grad_theta L(theta, D_i)                       (Eq. 2's gradient)
    meta_first_order  grad_theta L(theta - a sg(grad L(theta, D_i)), sg(state_i), D_{i+1})
    meta_exact        grad_theta L(theta - a grad L(theta, D_i), D_{i+1})          (Eq. 3)

`params` is a `{name: tensor}` dict (`dict(model.named_parameters())` or ported from jaxvo);
each step is `step(params, state, d_i, d_next)`, returning a loss (forward) or a gradient dict.
Two spellings of the same gradients: `autodiff="func"` composes `torch.func.grad` the way jaxvo
composes `jax.grad` (the exact step is grad of a function containing grad), `"autograd"` is the
classic `torch.autograd.grad` (`create_graph=True` for the exact step); both give bitwise-equal
gradients here, and the functorch wrappers cost some dispatch time.
"""

from __future__ import annotations

import torch
from torch.func import functional_call, grad, grad_and_value


def make_steps(model: torch.nn.Module, alpha: float, autodiff: str = "func") -> dict:
    """`{step name: fn(params, state, d_i, d_next)}` for a `task.VONet` `model`."""
    if autodiff == "autograd":
        return _autograd_steps(model, alpha)

    def task_loss(params, state, window):
        """`L(theta, D)` -> `(loss, new_state)`."""
        return functional_call(model, params, (window, state))

    def meta_loss(params, state, d_i, d_next, *, first_order: bool):
        """Eq. 3; first-order stops the gradient at the inner gradient and at the carried state."""
        inner_at = {k: p.detach() for k, p in params.items()} if first_order else params
        g, (_, mid_state) = grad_and_value(task_loss, has_aux=True)(inner_at, state, d_i)
        adapted = {k: p - alpha * g[k] for k, p in params.items()}
        return task_loss(adapted, mid_state, d_next)[0]

    def forward(params, state, d_i, d_next):
        with torch.no_grad():
            return task_loss(params, state, d_i)[0]

    def train(params, state, d_i, d_next):
        return grad(lambda p: task_loss(p, state, d_i)[0])(params)

    def meta_first_order(params, state, d_i, d_next):
        return grad(lambda p: meta_loss(p, state, d_i, d_next, first_order=True))(params)

    def meta_exact(params, state, d_i, d_next):
        return grad(lambda p: meta_loss(p, state, d_i, d_next, first_order=False))(params)

    return {"forward": forward, "train": train, "meta_first_order": meta_first_order, "meta_exact": meta_exact}


def _detach_state(state):
    stats, carry = state
    return ({k: tuple(x.detach() for x in v) for k, v in stats.items()},
            {k: tuple(x.detach() for x in v) for k, v in carry.items()})


def _autograd_steps(model, alpha: float) -> dict:
    """The same four steps with `torch.autograd.grad` on leaf copies of the parameters."""

    def task_loss(params, state, window):
        return functional_call(model, params, (window, state))

    def leaves(params):
        return {k: p.detach().requires_grad_() for k, p in params.items()}

    def meta(params, state, d_i, d_next, first_order):
        theta = leaves(params)
        inner, mid_state = task_loss(theta, state, d_i)
        g = torch.autograd.grad(inner, list(theta.values()), create_graph=not first_order)
        if first_order:
            mid_state = _detach_state(mid_state)
        adapted = {k: p - alpha * gi for (k, p), gi in zip(theta.items(), g)}
        outer = task_loss(adapted, mid_state, d_next)[0]
        return dict(zip(theta, torch.autograd.grad(outer, list(theta.values()))))

    def forward(params, state, d_i, d_next):
        with torch.no_grad():
            return task_loss(params, state, d_i)[0]

    def train(params, state, d_i, d_next):
        theta = leaves(params)
        return dict(zip(theta, torch.autograd.grad(task_loss(theta, state, d_i)[0], list(theta.values()))))

    return {"forward": forward, "train": train,
            "meta_first_order": lambda *a: meta(*a, first_order=True),
            "meta_exact": lambda *a: meta(*a, first_order=False)}
