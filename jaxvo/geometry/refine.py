"""Direct photometric refinement of a relative pose, with the target's depth held fixed.

The network's pose is a regression from images it sees at its own, low resolution; its small
rotations come out shrunk and biased (about 0.5 deg per frame of yaw at 32x96 is half a pixel).
Direct alignment (DSO, LSD-SLAM; D3VO and DF-VO put it behind a learned depth) instead finds the
pose that makes the warped source match the target to a fraction of a pixel: Gauss-Newton on
the per-pixel residual of Eq. 1's warp,

    r(xi, a, b) = exp(a) I_src(pi(K T exp(xi) D_t(p) K^-1 p)) + b - I_t(p),

over the in-view pixels, with an affine brightness change `(a, b)` between the two frames
(exposure drift) and Huber weights (iteratively reweighted least squares) so that occluded or
mis-predicted pixels do not pull the pose. `xi = (rx, ry, rz, tx, ty, tz)` is a right increment,
`T = T_0 pose_vec_to_matrix(xi)`, so it is expressed in the target camera's frame; the depth's
scale is the network's, and so the refined translation keeps the network's scale. Levenberg's
damping keeps a step from growing where the residual gives no curvature (an untextured image).

Pure and jit-able; `refine_pose` is vmapped over pairs by its caller.
"""

from __future__ import annotations

import chex
import jax
import jax.numpy as jnp
from jax.typing import ArrayLike

from jaxvo.geometry import camera, sampling, se3, warp
from jaxvo.geometry.intrinsics import scale_intrinsics

N_PARAMS = 8  # six pose parameters, log gain and offset
TILT_TERMS = {1: 2, 2: 5}  # `depth_tilt`'s terms by `tilt_degree`: (x, y), and with (x^2, x y, y^2)


def tilt_basis(height: int, width: int, dtype=jnp.float32, terms: int = TILT_TERMS[1]) -> jax.Array:
    """`(H, W, terms)` the image coordinates of each pixel centre in [-1, 1], x across and y
    down, and with `terms = 5` their products `(x^2 - 1/3, x y, y^2 - 1/3)` (zero mean over the
    image): `depth_tilt`'s log-depth is the basis times its parameters."""
    y = (jnp.arange(height, dtype=dtype) + 0.5) / height * 2.0 - 1.0
    x = (jnp.arange(width, dtype=dtype) + 0.5) / width * 2.0 - 1.0
    x, y = jnp.broadcast_arrays(x[None, :], y[:, None])
    cols = [x, y, x * x - 1.0 / 3.0, x * y, y * y - 1.0 / 3.0]
    return jnp.stack(cols[:terms], -1)


def _tilted(depth: jax.Array, params: jax.Array) -> jax.Array:
    """The depth `(H, W, 1)` times `exp(basis @ c)` when `params` carries the tilt `c` (`(8 + terms,)`)."""
    if params.shape[0] == N_PARAMS:
        return depth
    basis = tilt_basis(depth.shape[0], depth.shape[1], depth.dtype, params.shape[0] - N_PARAMS)
    return depth * jnp.exp(basis @ params[N_PARAMS:])[..., None]


def residuals(params: jax.Array, target: jax.Array, source: jax.Array, depth: jax.Array, T0: jax.Array,
              K: jax.Array) -> tuple[jax.Array, jax.Array]:
    """`(H * W * C,)` photometric residuals at `params` and `(H * W * C,)` their validity.

    Args:
        params: `(8,)` the pose increment `xi` (rad, network depth units), log gain, offset; or
            `(8 + terms,)` with the depth's tilt too (`refine_level(depth_tilt=...)`, `tilt_basis`).
        target: `(H, W, C)` target image `I_t`; source `(H, W, C)` `I_src`.
        depth: `(H, W, 1)` the target's depth; T0 `(4, 4)` the initial `T_src_tgt`; K `(3, 3)`.
    """
    T = se3.compose(T0, se3.pose_vec_to_matrix(params[:6]))
    coords, in_front = warp.source_coords(_tilted(depth, params)[None], T[None], K[None])
    sampled, inside = sampling.bilinear_sample(source[None], coords)
    valid = (inside & in_front)[0].astype(target.dtype)
    r = jnp.exp(params[6]) * sampled[0] + params[7] - target
    valid = jnp.broadcast_to(valid, r.shape)
    return (r * valid).reshape(-1), valid.reshape(-1)


def linearize(params: jax.Array, target: jax.Array, source: jax.Array, depth: jax.Array, T0: jax.Array,
              K: jax.Array) -> tuple[jax.Array, tuple[jax.Array, jax.Array]]:
    """`residuals` and their Jacobian `(H * W * C, 8)` in `params`, by the chain rule in closed
    form: what `jax.jacfwd(residuals)` gives, without pushing eight tangents through the warp
    and the sampler. With `P = T X` the target's point in the source camera (`T = T0
    pose_vec_to_matrix(xi)`, `X = D K^-1 p`) and `(u, v) = (K P)_{xy} / (K P)_z`:

        dr / dxi = e^a (I_u du/dP + I_v dv/dP) dP/dT dT/dxi,   dr / da = e^a I_s(u, v),   dr / db = 1,

    `du/dP = (K_0 - u K_2) / (K P)_z` (rows of K), `dP_i / dT_ij = X_j`, and `dT/dxi` (12 x 6)
    by `jax.jacfwd` of the 4x4 map alone. With the depth's tilt (`params` `(8 + terms,)`, the
    depth `D exp(basis @ c)`), `dP / d log D = R X` and `dr / dc = (dr / d log D) basis`. Returns
    `(J, (r, valid))` as `jacfwd(..., has_aux)`, `J` `(H * W * C, len(params))`.
    """
    xi = params[:6]
    depth = _tilted(depth, params)
    T_of = lambda q: se3.compose(T0, se3.pose_vec_to_matrix(q))[:3, :4].reshape(12)  # noqa: E731
    dT = jax.jacfwd(T_of)(xi)  # (12, 6)
    T = se3.compose(T0, se3.pose_vec_to_matrix(xi))
    X = camera.backproject(jnp.maximum(depth, warp.DEPTH_CLAMP)[None], K[None])  # (1, H, W, 3), as warp.source_points
    P = se3.transform_points(T[None, None, None], X)
    coords, in_front = camera.project(P, K[None])
    sampled, s_u, s_v, inside = sampling.bilinear_sample_with_gradient(source[None], coords)
    X, P, coords, in_front, sampled, s_u, s_v, inside = (
        x[0] for x in (X, P, coords, in_front, sampled, s_u, s_v, inside))
    safe_z = jnp.where(in_front, (P @ K[2])[..., None], 1.0)  # (K P)_z, as camera.project divides by
    valid = jnp.broadcast_to((inside & in_front).astype(target.dtype), target.shape)
    gain = jnp.exp(params[6])
    r = (gain * sampled + params[7] - target) * valid
    du_dP = (K[0] - coords[..., :1] * K[2]) / safe_z  # (H, W, 3)
    dv_dP = (K[1] - coords[..., 1:] * K[2]) / safe_z
    g = gain * (s_u[..., None] * du_dP[:, :, None] + s_v[..., None] * dv_dP[:, :, None])  # (H, W, C, 3)
    Xh = jnp.concatenate([X, jnp.ones_like(X[..., :1])], -1)  # (H, W, 4)
    J_T = (g[..., :, None] * Xh[:, :, None, None, :]).reshape(*target.shape, 12)  # dr/dT, (H, W, C, 12)
    cols = [J_T @ dT, (gain * sampled)[..., None], jnp.ones_like(r)[..., None]]
    if params.shape[0] > N_PARAMS:  # d r / d log D = g . (R X), times the tilt's basis
        j_log_depth = jnp.sum(g * (X @ T[:3, :3].T)[:, :, None, :], -1)  # (H, W, C)
        basis = tilt_basis(*target.shape[:2], target.dtype, params.shape[0] - N_PARAMS)
        cols.append(j_log_depth[..., None] * basis[:, :, None, :])
    J = jnp.concatenate(cols, -1) * valid[..., None]
    return J.reshape(-1, params.shape[0]), (r.reshape(-1), valid.reshape(-1))


def solve_spd(A: jax.Array, b: jax.Array) -> jax.Array:
    """`A^-1 b` for a small symmetric positive-definite `A` `(n, n)`, by an unrolled Cholesky
    factorisation in plain jnp (no LAPACK call, which an executable loaded by `jaxvo.aot` in
    a fresh process could not run)."""
    n = A.shape[0]
    L = [[None] * n for _ in range(n)]
    for j in range(n):
        d = A[j, j] - sum(L[j][k] ** 2 for k in range(j))
        L[j][j] = jnp.sqrt(jnp.maximum(d, 1e-30))
        for i in range(j + 1, n):
            L[i][j] = (A[i, j] - sum(L[i][k] * L[j][k] for k in range(j))) / L[j][j]
    y = []
    for i in range(n):
        y.append((b[i] - sum(L[i][k] * y[k] for k in range(i))) / L[i][i])
    x = [None] * n
    for i in reversed(range(n)):
        x[i] = (y[i] - sum(L[k][i] * x[k] for k in range(i + 1, n))) / L[i][i]
    return jnp.stack(x)


def refine_level(target: ArrayLike, source: ArrayLike, depth: ArrayLike, T_src_tgt: ArrayLike, K: ArrayLike, *,
                 iters: int = 8, huber: float = 0.02, damping: float = 1e-3, affine: bool = True,
                 translation: bool | tuple = True, jacobian: str = "analytic",
                 weight: ArrayLike | None = None, depth_tilt: float | None = None,
                 tilt0: ArrayLike | None = None, return_tilt: bool = False, tilt_degree: int = 1) -> jax.Array:
    """Refines `T_src_tgt` by Gauss-Newton on the warp's photometric residuals.

    Args:
        target: `(H, W, C)` target image `I_t` in [0, 1].
        source: `(H, W, C)` source image.
        depth: `(H, W, 1)` the target's depth (held fixed).
        T_src_tgt: `(4, 4)` initial target-to-source transform (the network's pose).
        K: `(3, 3)` intrinsics of both images (px).
        iters: Gauss-Newton iterations (static).
        huber: Huber threshold of a residual (intensity units); larger residuals get weight `huber / |r|`.
        damping: Levenberg's initial damping, relative to the normal matrix's diagonal (plus 1e-9
            absolute); divided by 10 after a step that lowers the cost, multiplied by 10 after one that does not.
        affine: also estimate a brightness gain and offset between the frames.
        translation: also refine the translation (False: the rotation only, the network's translation kept).
        jacobian: "analytic" (`linearize`: the derivative by the chain rule in closed form, 2-3x
            faster) or "autodiff" (`jax.jacfwd` of the residuals, its oracle in the tests).
        weight: `(H, W, 1)` a weight >= 0 of each target pixel's residuals, in the robust cost
            and the normal equations (None: all 1; a pixel of weight 0 takes no part).
        depth_tilt: None (off), or also estimate a tilt of the target's depth, `D exp(cx x + cy
            y)` with `(x, y)` in [-1, 1] across and down the image (`tilt_basis`), with a
            Gaussian prior `0.5 depth_tilt M |c|^2` in the cost (M the number of residuals, so
            that the weight reads per residual, as the residuals' squares do). The network's
            depth errors have such a left-right tilt, which a refinement that holds the depth
            fixed turns into yaw (jaxvo/pretrained/README.md); the tilt is the refinement's
            own, returned only with `return_tilt`.
        tilt0: `(terms,)` the tilt to start from (None: zero), with `depth_tilt`; the prior pulls
            toward zero.
        return_tilt: return `(T, tilt (terms,))` instead of `T` (with `depth_tilt`).
        tilt_degree: 1 (the plane, `(cx, cy)`) or 2 (also `x^2`, `x y`, `y^2`: a log-depth
            quadratic across the image; `tilt_basis`).

    Returns:
        `(4, 4)` the refined `T_src_tgt`; the initial one where an iteration gives a non-finite
        or larger robust cost.
    """
    target, source, depth = jnp.asarray(target), jnp.asarray(source), jnp.asarray(depth)
    T0, K = jnp.asarray(T_src_tgt, target.dtype), jnp.asarray(K, target.dtype)
    chex.assert_rank([target, source, depth, T0, K], [3, 3, 3, 2, 2])
    chex.assert_equal_shape([target, source])
    if jacobian not in ("autodiff", "analytic"):
        raise ValueError(f"jacobian={jacobian!r}: expected 'autodiff' or 'analytic'")
    if tilt_degree not in TILT_TERMS:
        raise ValueError(f"tilt_degree={tilt_degree!r}: expected 1 or 2")
    n = N_PARAMS + (TILT_TERMS[tilt_degree] if depth_tilt is not None else 0)
    free = jnp.ones(n, target.dtype)
    if not affine:
        free = free.at[6:].set(0.0)
    for i, on in enumerate((translation,) * 3 if isinstance(translation, bool) else translation):
        if not on:
            free = free.at[3 + i].set(0.0)

    def fn(p):
        return residuals(p, target, source, depth, T0, K)

    def with_aux(p):  # the residuals as the output and, with their validity, as the aux of jacfwd
        r, valid = fn(p)
        return r, (r, valid)

    pixel_w = 1.0 if weight is None else jnp.broadcast_to(jnp.asarray(weight, target.dtype), target.shape).reshape(-1)

    prior = None if depth_tilt is None else jnp.zeros(n, target.dtype).at[N_PARAMS:].set(float(depth_tilt) * target.size)

    def cost(r, p):
        a = jnp.abs(r)
        data = jnp.sum(pixel_w * jnp.where(a < huber, 0.5 * a**2, huber * (a - 0.5 * huber)))
        return data if prior is None else data + 0.5 * jnp.sum(prior * p**2)

    def step(carry, _):
        p, best, lam = carry
        if jacobian == "analytic":
            J, (r, valid) = linearize(p, target, source, depth, T0, K)
        else:
            J, (r, valid) = jax.jacfwd(with_aux, has_aux=True)(p)  # (M, 8) and the residuals, one pass
        J = J * free
        w = jnp.where(jnp.abs(r) < huber, 1.0, huber / jnp.maximum(jnp.abs(r), 1e-12)) * valid * pixel_w
        H = (J * w[:, None]).T @ J
        g = (J * w[:, None]).T @ r
        if prior is not None:
            H, g = H + jnp.diag(prior), g + prior * p
        H = H + lam * jnp.diag(jnp.diag(H)) + 1e-9 * jnp.eye(n, dtype=H.dtype)
        new = p - solve_spd(H, g) * free
        c = cost(fn(new)[0], new)
        ok = jnp.isfinite(c) & jnp.all(jnp.isfinite(new)) & (c <= best)
        # Levenberg: a step that lowers the cost is taken and the damping relaxed; one that
        # does not is refused and the next is damped ten times more.
        return (jnp.where(ok, new, p), jnp.where(ok, c, best), jnp.where(ok, lam * 0.1, lam * 10.0)), None

    p0 = jnp.zeros(n, target.dtype)
    if depth_tilt is not None and tilt0 is not None:
        p0 = p0.at[N_PARAMS:].set(jnp.asarray(tilt0, target.dtype))
    (p, _, _), _ = jax.lax.scan(step, (p0, cost(fn(p0)[0], p0), jnp.asarray(damping, target.dtype)), None, length=iters)
    T = se3.compose(T0, se3.pose_vec_to_matrix(p[:6]))
    return (T, p[N_PARAMS:]) if return_tilt else T


def refine_pose(target: ArrayLike, source: ArrayLike, depth: ArrayLike, T_src_tgt: ArrayLike, K: ArrayLike, *,
                levels: int = 1, weight: ArrayLike | None = None, **kw) -> jax.Array:
    """`refine_level` coarse to fine over `levels` pyramid levels (static; 1: the images' own size).

    Each coarser level halves the images (2x2 means), the depth (2x2 means of inverse depth),
    the pixel weights `(H, W, 1)` (2x2 means; None: all 1) and the intrinsics
    (`scale_intrinsics`), so that a motion of several pixels at full size is
    within the bilinear gradient's reach at the coarsest; its pose starts the next finer level.
    `H` and `W` must be divisible by `2 ** (levels - 1)`. Keywords as `refine_level`; with
    `depth_tilt` each level starts from the tilt the coarser one found.
    """
    target, source, depth = jnp.asarray(target), jnp.asarray(source), jnp.asarray(depth)
    K = jnp.asarray(K, target.dtype)
    w = None if weight is None else jnp.asarray(weight, target.dtype)
    pyramid = [(target, source, 1.0 / jnp.maximum(depth, 1e-3), w, K)]
    for _ in range(levels - 1):
        t, s_, inv, w, k = pyramid[-1]
        pyramid.append((*(sampling.area_downsample(x, 2) for x in (t, s_, inv)),
                        None if w is None else sampling.area_downsample(w, 2), scale_intrinsics(k, 0.5, 0.5)))
    T = jnp.asarray(T_src_tgt, target.dtype)
    tilt = None
    for t, s_, inv, w, k in reversed(pyramid):
        if kw.get("depth_tilt") is None:
            T = refine_level(t, s_, 1.0 / inv, T, k, weight=w, **kw)
        else:  # the depth's tilt, in image coordinates, carries over from level to level
            T, tilt = refine_level(t, s_, 1.0 / inv, T, k, weight=w, tilt0=tilt, return_tilt=True, **kw)
    return T
