"""PyTorch mirror of jaxvo's task loss `L(theta, D)` (jaxvo.meta.task) and its geometry and losses.

`VONet.forward(window, state)` *is* the task loss, so that `torch.func.functional_call` can swap
in any parameters theta (plain, adapted, or tracked by nested `torch.func.grad`). Shapes: window
`images` `(B, N, 3, H, W)` in [0, 1] and `K` `(B, 3, 3)`; state `(stats, carry)` with stats
`{layer: (mean (B,), var (B,))}` and carry `{'depth': (h, c), 'pose': (h, c)}`, `(B, C, h, w)` each.
Per-pair tensors fold pairs into the batch: `P = B (N - 1)`.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from torch_ref.nets import DepthNet, MaskNet, PoseNet, Tape

_DEPTH_CLAMP, _MIN_Z, _TOL, _EPS = 1e-3, 1e-3, 1e-3, 1e-7  # jaxvo.geometry.{warp,camera,sampling}, losses
_C1, _C2 = 0.01**2, 0.03**2


def euler_to_matrix(a: torch.Tensor) -> torch.Tensor:
    """`(..., 3)` angles `(rx, ry, rz)` -> `(..., 3, 3)` rotation `Rz @ Ry @ Rx` (jaxvo.geometry.se3)."""
    cx, cy, cz = torch.cos(a).unbind(-1)
    sx, sy, sz = torch.sin(a).unbind(-1)
    rows = [
        [cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx],
        [sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx],
        [-sy, cy * sx, cy * cx],
    ]
    return torch.stack([torch.stack(r, dim=-1) for r in rows], dim=-2)


def scale_intrinsics(K: torch.Tensor, sx: float, sy: float) -> torch.Tensor:
    """`(B, 3, 3)` intrinsics of an image resized by `(sx, sy)`, pixel-centre convention."""
    S = K.new_tensor([[sx, 0.0, 0.5 * sx - 0.5], [0.0, sy, 0.5 * sy - 0.5], [0.0, 0.0, 1.0]])
    return S @ K


def inverse_warp(src, depth, R, t, K):
    """Eq. 1: backproject target pixels, move them by `T_src_tgt = [R | t]`, project, sample the source.

    Args:
        src: `(P, C, H, W)` source images `I_{t-1}`.
        depth: `(P, 1, H, W)` target depth (m).
        R: `(P, 3, 3)` and t: `(P, 3)`, the target-to-source transform.
        K: `(P, 3, 3)` intrinsics (px).

    Returns:
        `warped` `(P, C, H, W)` (zero out of view) and `valid` `(P, 1, H, W)` in {0, 1}.
    """
    _, _, h, w = depth.shape
    v, u = torch.meshgrid(torch.arange(h, dtype=src.dtype), torch.arange(w, dtype=src.dtype), indexing="ij")
    pix = torch.stack([u, v, torch.ones_like(u)], dim=-1)  # (H, W, 3)
    rays = torch.einsum("bij,hwj->bhwi", torch.linalg.inv(K), pix)
    points = rays * depth.clamp_min(_DEPTH_CLAMP).permute(0, 2, 3, 1)
    points = torch.einsum("bij,bhwj->bhwi", R, points) + t[:, None, None]
    p = torch.einsum("bij,bhwj->bhwi", K, points)
    z = p[..., 2:3]
    in_front = z > _MIN_Z
    coords = p[..., :2] / torch.where(in_front, z, torch.ones_like(z))  # (P, H, W, 2) as (u, v)
    cu, cv = coords.unbind(-1)
    # align_corners=True: -1 and 1 are the centres of the border pixels, so pixel u maps to
    # 2u / (W - 1) - 1; zero padding matches jaxvo's bilinear_sample (cv2 BORDER_CONSTANT).
    grid = torch.stack([cu * (2.0 / (w - 1)) - 1.0, cv * (2.0 / (h - 1)) - 1.0], dim=-1)
    sampled = F.grid_sample(src, grid, mode="bilinear", padding_mode="zeros", align_corners=True)
    inside = (cu >= -_TOL) & (cu <= w - 1 + _TOL) & (cv >= -_TOL) & (cv <= h - 1 + _TOL)
    valid = (inside[..., None] & in_front).permute(0, 3, 1, 2).to(src.dtype)
    return sampled * valid, valid


def _box(x: torch.Tensor, size: int) -> torch.Tensor:
    """Mean over `size x size` windows, reflect-padded: same size out."""
    r = size // 2
    return F.avg_pool2d(F.pad(x, (r, r, r, r), mode="reflect"), size, stride=1)


def ssim(x, y, window: int = 5):
    """Per-pixel SSIM `(P, C, H, W)` with a uniform `window x window` filter (jaxvo.losses.photometric)."""
    mu_x, mu_y = _box(x, window), _box(y, window)
    var_x = _box(x * x, window) - mu_x**2
    var_y = _box(y * y, window) - mu_y**2
    cov = _box(x * y, window) - mu_x * mu_y
    return (2 * mu_x * mu_y + _C1) * (2 * cov + _C2) / ((mu_x**2 + mu_y**2 + _C1) * (var_x + var_y + _C2))


def _masked_mean(values, weights):
    return (values * weights).sum() / (weights.sum() + _EPS)


def appearance_loss(target, warped, valid, mask, lcfg):
    """`L_a = lambda_m L_m + (1 - alpha_s) mean(M |I_hat - I|) + alpha_s mean((1 - SSIM) / 2)` (sec. 4.4)."""
    l1 = (warped - target).abs().mean(dim=1, keepdim=True)
    dssim = ((1.0 - ssim(warped, target, lcfg.ssim_window)) / 2.0).clamp(0.0, 1.0).mean(dim=1, keepdim=True)
    weighted = l1 if mask is None else mask * l1
    loss = (1.0 - lcfg.alpha_s) * _masked_mean(weighted, valid) + lcfg.alpha_s * _masked_mean(dssim, valid)
    if mask is not None:
        loss = loss - lcfg.lambda_m * torch.log(mask.clamp(_EPS, 1.0)).mean()
    return loss


def edge_aware_smoothness(disp, image):
    """`mean |d_x D| exp(-|d_x I|) + |d_y D| exp(-|d_y I|)` on mean-normalised disparity `(P, 1, H, W)`."""
    d = disp / (disp.mean(dim=(1, 2, 3), keepdim=True) + _EPS)
    dx, dy = (d[..., 1:] - d[..., :-1]).abs(), (d[:, :, 1:] - d[:, :, :-1]).abs()
    ix = (image[..., 1:] - image[..., :-1]).abs().mean(dim=1, keepdim=True)
    iy = (image[:, :, 1:] - image[:, :, :-1]).abs().mean(dim=1, keepdim=True)
    return (dx * torch.exp(-ix)).mean() + (dy * torch.exp(-iy)).mean()


def _pairs(x: torch.Tensor, n: int, which: slice) -> torch.Tensor:
    """Frames `which` (`:-1` sources, `1:` targets) of `(B * N, ...)` -> `(B (N - 1), ...)`."""
    return x.unflatten(0, (-1, n))[:, which].flatten(0, 1)


class VONet(nn.Module):
    """DepthNet + PoseNet + MaskNet; `forward` is jaxvo's `task_loss` (jaxvo.meta.task).

    Args (constructor):
        cfg: a `jaxvo.config.Config` (its `model`, `loss` sections are read).
        beta: feature-alignment rate (1.0 = plain LayerNorm).
        carry_index: frame after which statistics and ConvLSTM state are handed on.
        memory_format: `torch.channels_last` or `torch.contiguous_format` for image tensors.
    """

    def __init__(self, cfg, *, beta: float, carry_index: int = 0, memory_format=torch.contiguous_format):
        super().__init__()
        self.depth, self.pose, self.mask = DepthNet(cfg.model), PoseNet(cfg.model), MaskNet(cfg.model)
        self.lcfg, self.beta, self.carry_index, self.memory_format = cfg.loss, beta, carry_index, memory_format

    def forward(self, window: dict, state: tuple) -> tuple[torch.Tensor, tuple]:
        """`L(theta, D)` of one window -> `(loss, new_state)`."""
        images, K = window["images"], window["K"]
        b, n, _, h, w = images.shape
        stats, carry = state
        tape = Tape(stats, self.beta, self.carry_index)
        frames = images.flatten(0, 1).contiguous(memory_format=self.memory_format)
        disp, depth, depth_state = self.depth(frames, n, tape, carry.get("depth"))
        pose, pose_state = self.pose(frames, disp[0], n, tape, carry.get("pose"))
        pose = pose.flatten(0, 1)  # (P, 6) vectors of T_{t-1 <- t}
        R, t = euler_to_matrix(pose[:, :3]), pose[:, 3:]

        pyramid = []
        for s, dep in enumerate(depth):
            hs, ws = dep.shape[2:4]
            img = frames if s == 0 else F.interpolate(frames, size=(hs, ws), mode="bilinear", antialias=True,
                                                      align_corners=False)  # = jax.image.resize 'linear'
            Ks = scale_intrinsics(K, ws / w, hs / h).repeat_interleave(n - 1, dim=0)
            warped, valid = inverse_warp(_pairs(img, n, slice(None, -1)), _pairs(dep, n, slice(1, None)), R, t, Ks)
            pyramid.append((_pairs(img, n, slice(1, None)), warped, valid))

        masks = [None] * len(pyramid)
        if self.lcfg.use_mask:
            target, warped = pyramid[0][0], pyramid[0][1]
            masks = self.mask(torch.cat([target, warped, (warped - target).abs()], dim=1), n - 1, tape)

        app, smooth = [], []
        for s, ((target, warped, valid), mask, dsp) in enumerate(zip(pyramid, masks, disp)):
            app.append(appearance_loss(target, warped, valid, mask, self.lcfg))
            smooth.append(edge_aware_smoothness(_pairs(dsp, n, slice(1, None)), target) / 2.0**s)
        loss = self.lcfg.lambda_a * torch.stack(app).mean() + self.lcfg.lambda_r * torch.stack(smooth).mean()
        new_carry = {"depth": depth_state, "pose": pose_state} if carry else {}
        return loss, ({**stats, **tape.stats_out}, new_carry)
