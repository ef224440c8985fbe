"""PyTorch mirror of `jaxvo.nets`: DepthNet, PoseNet and MaskNet with aligned LayerNorm and ConvLSTM.

Layout: torch's natural NCHW, with the window folded into the batch: a feature map of a
window is `(B * N, C, H, W)` (`B * (N - 1)` for pairs), frames of one window consecutive, and
every layer is told `n` (frames per window) where it needs the window axis back. The memory
format (contiguous NCHW or channels_last) is the caller's choice: nothing here depends on it.

Parameter names are jaxvo's parameter paths joined with '.', `kernel` renamed to `weight`
(`depth.encoder.layers.0a.conv.weight`), so a jaxvo params dict ports by name
(`torch_reference.port`). Statistics and ConvLSTM state are explicit inputs and outputs, as
in jaxvo; no module keeps state between calls.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

IMAGE_MEAN, IMAGE_STD = 0.45, 0.225  # input standardisation of [0, 1] images (jaxvo.nets.depth_net)


class Tape:
    """Statistics into and out of the normalisation layers during one forward pass.

    `stats_in[name]` and `stats_out[name]` are `(mean, var)` pairs of `(B,)` tensors.
    """

    def __init__(self, stats: dict, beta: float, carry_index: int):
        self.stats_in, self.beta, self.carry_index = stats, beta, carry_index
        self.stats_out: dict = {}
        self._weights: dict = {}

    def align_weights(self, n: int, like: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Eq. 6 unrolled over a window: `F_t = carry_w[t] F_{-1} + sum_j W[t, j] F_hat_j`.

        Returns `W` `(N, N)` and `carry_w` `(N,)`, built once per window length and pass.
        """
        if n not in self._weights:
            t = torch.arange(n, device=like.device)
            lag = t[:, None] - t[None, :]
            decay = 1.0 - self.beta
            w = torch.where(lag >= 0, self.beta * decay ** lag.clamp(min=0), 0.0)  # 0^0 = 1 on the diagonal
            self._weights[n] = (w.to(like.dtype), (decay ** (t + 1)).to(like.dtype))
        return self._weights[n]


class AlignedNorm(nn.Module):
    """LayerNorm over `C x H x W` (or `C`) per frame, with statistics aligned over time (Eqs. 4-7)."""

    def __init__(self, features: int, name: str, eps: float):
        super().__init__()
        self.scale = nn.Parameter(torch.ones(features))
        self.bias = nn.Parameter(torch.zeros(features))
        self.layer_name, self.eps = name, eps

    def forward(self, x: torch.Tensor, n: int, tape: Tape) -> torch.Tensor:
        """`x` `(B * N, C, H, W)` or `(B * N, C)` -> normalised, same shape; writes `tape`."""
        var, mean = torch.var_mean(x, dim=tuple(range(1, x.ndim)), correction=0)  # F_hat, (B * N,)
        w, carry_w = tape.align_weights(n, x)
        prev_mean, prev_var = tape.stats_in[self.layer_name]
        mean = carry_w * prev_mean[:, None] + mean.view(-1, n) @ w.T  # F_t, (B, N)
        var = carry_w * prev_var[:, None] + var.view(-1, n) @ w.T
        k = tape.carry_index
        tape.stats_out[self.layer_name] = (mean[:, k], var[:, k])
        # gamma (x - mu) / sigma + delta as one multiply-add: a = gamma / sigma, b = delta - mu a.
        per_frame = (-1,) + (1,) * (x.ndim - 1)
        per_channel = (1, -1) + (1,) * (x.ndim - 2)
        inv = torch.rsqrt(var.reshape(per_frame) + self.eps)
        a = inv * self.scale.view(per_channel)
        b = self.bias.view(per_channel) - mean.reshape(per_frame) * a
        return torch.addcmul(b, x, a)


def _same_conv(cin: int, cout: int, kernel: int, stride: int = 1) -> nn.Conv2d:
    """A convolution padded like XLA's 'SAME' at stride 1 (odd kernels: symmetric k // 2)."""
    assert kernel % 2 == 1, "jaxvo's configs use odd kernels"
    return nn.Conv2d(cin, cout, kernel, stride, padding=kernel // 2 if stride == 1 else 0)


def _apply_same(conv: nn.Conv2d, x: torch.Tensor) -> torch.Tensor:
    """Applies `conv` with XLA 'SAME' padding: at stride 2 the odd extra pixel goes bottom/right."""
    s = conv.stride[0]
    if s == 1:
        return conv(x)
    k, pads = conv.kernel_size[0], []
    for size in (x.shape[3], x.shape[2]):  # F.pad order: width, then height
        total = max((-(-size // s) - 1) * s + k - size, 0)
        pads += [total // 2, total - total // 2]
    return conv(F.pad(x, pads))


class ConvNorm(nn.Module):
    """Conv -> aligned LayerNorm -> ReLU; `(B * N, Cin, H, W)` -> `(B * N, Cout, H / s, W / s)`."""

    def __init__(self, cin, cout, kernel, stride, name, *, eps):
        super().__init__()
        self.conv = _same_conv(cin, cout, kernel, stride)
        self.norm = AlignedNorm(cout, name, eps)

    def forward(self, x, n, tape):
        return torch.relu(self.norm(_apply_same(self.conv, x), n, tape))


class DenseNorm(nn.Module):
    """Linear -> aligned LayerNorm -> ReLU on `(B * N, C)`."""

    def __init__(self, cin, cout, name, *, eps):
        super().__init__()
        self.dense = nn.Linear(cin, cout)
        self.norm = AlignedNorm(cout, name, eps)

    def forward(self, x, n, tape):
        return torch.relu(self.norm(self.dense(x), n, tape))


class ConvHead(nn.Module):
    """Output 3x3 convolution, no normalisation or activation."""

    def __init__(self, cin, cout):
        super().__init__()
        self.conv = _same_conv(cin, cout, 3)

    def forward(self, x):
        return self.conv(x)


def upsample_to(x: torch.Tensor, height: int, width: int) -> torch.Tensor:
    """Nearest 2x upsampling of `(B', C, h, w)` cropped to `(height, width)` (jaxvo: repeat + crop)."""
    return F.interpolate(x, scale_factor=2, mode="nearest")[:, :, :height, :width]


class ConvLSTM(nn.Module):
    """ConvLSTM cell `i, f, o, g = conv([x_t, h_{t-1}])`, run sequentially over the window."""

    def __init__(self, channels: int, kernel: int):
        super().__init__()
        self.gates = _same_conv(2 * channels, 4 * channels, kernel)

    def forward(self, x, n, state, carry_index):
        """`x` `(B * N, C, h, w)`, `state` `(h, c)` each `(B, C, h, w)` -> hidden states, carried state."""
        xs = x.unflatten(0, (-1, n))
        h, c = state
        hs, carried = [], None
        for t in range(n):
            i, f, o, g = self.gates(torch.cat([xs[:, t], h], dim=1)).chunk(4, dim=1)
            c = torch.sigmoid(f + 1.0) * c + torch.sigmoid(i) * torch.tanh(g)  # +1: forget-gate bias
            h = torch.sigmoid(o) * torch.tanh(c)
            hs.append(h)
            if t == carry_index:
                carried = (h, c)
        return torch.stack(hs, dim=1).flatten(0, 1), carried


class Encoder(nn.Module):
    """Levels of (stride-2 ConvNorm, stride-1 ConvNorm); optional ConvLSTM at the bottom."""

    def __init__(self, cin, channels, kernels, name, *, lstm_kernel, use_lstm, eps):
        super().__init__()
        layers = {}
        for i, (c, k) in enumerate(zip(channels, kernels)):
            layers[f"{i}a"] = ConvNorm(cin, c, k, 2, f"{name}.enc{i}a", eps=eps)
            layers[f"{i}b"] = ConvNorm(c, c, k, 1, f"{name}.enc{i}b", eps=eps)
            cin = c
        self.layers = nn.ModuleDict(layers)
        self.levels = len(channels)
        self.lstm = ConvLSTM(channels[-1], lstm_kernel) if use_lstm else None

    def forward(self, x, n, tape, state):
        """`(B * N, C, H, W)` -> per-level features (finest first), carried LSTM state."""
        skips = []
        for i in range(self.levels):
            x = self.layers[f"{i}b"](self.layers[f"{i}a"](x, n, tape), n, tape)
            skips.append(x)
        if self.lstm is not None:
            skips[-1], state = self.lstm(skips[-1], n, state, tape.carry_index)
        return skips, state


class Decoder(nn.Module):
    """Upsample -> ConvNorm -> concat skip -> ConvNorm per level; sigmoid heads at the finest scales."""

    def __init__(self, channels, name, *, num_scales, out_channels, eps):
        super().__init__()
        levels = len(channels)
        dec = [max(channels[0] // 2, 4)] + list(channels[:-1])
        ups, iconvs, heads = {}, {}, {}
        cin = channels[-1]
        for j in reversed(range(levels)):
            ups[str(j)] = ConvNorm(cin, dec[j], 3, 1, f"{name}.up{j}", eps=eps)
            skip = channels[j - 1] if j > 0 else 0
            iconvs[str(j)] = ConvNorm(dec[j] + skip, dec[j], 3, 1, f"{name}.iconv{j}", eps=eps)
            if j < num_scales:
                heads[str(j)] = ConvHead(dec[j], out_channels)
            cin = dec[j]
        self.ups, self.iconvs, self.heads = nn.ModuleDict(ups), nn.ModuleDict(iconvs), nn.ModuleDict(heads)
        self.levels, self.num_scales = levels, num_scales

    def forward(self, skips, size, n, tape):
        """Encoder features and input `(H, W)` -> sigmoid maps `(B * N, 1, H_s, W_s)`, finest first."""
        sizes = [tuple(size)] + [tuple(s.shape[2:4]) for s in skips[:-1]]
        x, outs = skips[-1], {}
        for j in reversed(range(self.levels)):
            x = self.ups[str(j)](upsample_to(x, *sizes[j]), n, tape)
            if j > 0:
                x = torch.cat([x, skips[j - 1]], dim=1)
            x = self.iconvs[str(j)](x, n, tape)
            if j < self.num_scales:
                outs[j] = torch.sigmoid(self.heads[str(j)](x))
        return [outs[s] for s in range(self.num_scales)]


class DepthNet(nn.Module):
    """`(B * N, 3, H, W)` frames -> multi-scale disparity and depth `(B * N, 1, H_s, W_s)`."""

    def __init__(self, cfg):
        super().__init__()
        self.encoder = Encoder(3, cfg.depth_channels, cfg.depth_kernels, "depth", lstm_kernel=cfg.lstm_kernel,
                               use_lstm=cfg.conv_lstm, eps=cfg.norm_eps)
        self.decoder = Decoder(cfg.depth_channels, "depth", num_scales=cfg.num_scales, out_channels=1,
                               eps=cfg.norm_eps)
        self.disp_min, self.disp_max = 1.0 / cfg.max_depth, 1.0 / cfg.min_depth

    def forward(self, frames, n, tape, state):
        skips, state = self.encoder((frames - IMAGE_MEAN) / IMAGE_STD, n, tape, state)
        sig = self.decoder(skips, frames.shape[2:4], n, tape)
        disp = [self.disp_min + (self.disp_max - self.disp_min) * s for s in sig]
        return disp, [1.0 / d for d in disp], state


class _Branch(nn.Module):
    """ConvNorm -> global average pool -> DenseNorm -> Linear(3)."""

    def __init__(self, cin, hidden, name, *, eps):
        super().__init__()
        self.conv = ConvNorm(cin, cin, 3, 1, f"{name}.conv", eps=eps)
        self.fc = DenseNorm(cin, hidden, f"{name}.fc", eps=eps)
        self.out = nn.Linear(hidden, 3)

    def forward(self, x, n, tape):
        """`(B * (N - 1), C, h, w)` -> `(B * (N - 1), 3)`."""
        return self.out(self.fc(self.conv(x, n, tape).mean(dim=(2, 3)), n, tape))


class PoseNet(nn.Module):
    """`[I_{t-1}, I_t, D_{t-1}, D_t]` of each pair -> `(B, N - 1, 6)` poses of `T_prev_cur`."""

    def __init__(self, cfg):
        super().__init__()
        self.encoder = Encoder(8, cfg.pose_channels, cfg.pose_kernels, "pose", lstm_kernel=cfg.lstm_kernel,
                               use_lstm=cfg.conv_lstm, eps=cfg.norm_eps)
        c = cfg.pose_channels[-1]
        self.rotation = _Branch(c, cfg.pose_hidden, "pose.rot", eps=cfg.norm_eps)
        self.translation = _Branch(c, cfg.pose_hidden, "pose.trans", eps=cfg.norm_eps)
        self.scale = cfg.pose_scale

    def forward(self, frames, disp, n, tape, state):
        """`frames` `(B * N, 3, H, W)`, full-resolution `disp` `(B * N, 1, H, W)` -> poses, state."""
        images = ((frames - IMAGE_MEAN) / IMAGE_STD).unflatten(0, (-1, n))
        nd = (disp / disp.mean(dim=(1, 2, 3), keepdim=True)).unflatten(0, (-1, n))
        x = torch.cat([images[:, :-1], images[:, 1:], nd[:, :-1], nd[:, 1:]], dim=2).flatten(0, 1)
        skips, state = self.encoder(x, n - 1, tape, state)
        feat = skips[-1]
        vec = torch.cat([self.rotation(feat, n - 1, tape), self.translation(feat, n - 1, tape)], dim=-1)
        return self.scale * vec.unflatten(0, (-1, n - 1)), state


class MaskNet(nn.Module):
    """`(B * (N - 1), 9, H, W)` residual inputs -> masks `(B * (N - 1), 1, H_s, W_s)`, finest first."""

    def __init__(self, cfg):
        super().__init__()
        self.encoder = Encoder(9, cfg.mask_channels, cfg.mask_kernels, "mask", lstm_kernel=cfg.lstm_kernel,
                               use_lstm=False, eps=cfg.norm_eps)
        self.decoder = Decoder(cfg.mask_channels, "mask", num_scales=cfg.num_scales, out_channels=1,
                               eps=cfg.norm_eps)

    def forward(self, x, n, tape):
        skips, _ = self.encoder(x, n, tape, None)
        return self.decoder(skips, x.shape[2:4], n, tape)
