"""Single-image depth metrics (Eigen et al.; SfMLearner / monodepth2's `compute_errors`), in NumPy.

The protocol of monodepth2's `evaluate_depth.py`, without its Eigen crop or resizing:

1. valid pixels are those with `min_depth < gt < max_depth` (0 in a depth PNG means no depth);
2. the estimate is scaled (`scaling`): `median` multiplies each image by
   `median(gt) / median(est)` over its valid pixels (SfMLearner, monodepth2: the default for
   monocular estimates, whose scale is unknown); `global` uses one factor for the whole set,
   `median(all valid gt) / median(all valid est)` pooled over every image; `none` keeps the
   estimate's own (metric) scale;
3. the scaled estimate is clipped to `[min_depth, max_depth]`;
4. the seven errors are computed per image and averaged over images (not pooled over pixels).

Depth maps are `(H, W)` float z-depth in m; files are 16-bit PNGs holding `depth * 256`
(KITTI) or `depth * 5000` (TUM), 0 = no depth, or `.npy` float arrays.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from jaxvo.data import image_io
from jaxvo.data.folder import _natural_key  # the frame order of `open_folder`

METRICS = ("abs_rel", "sq_rel", "rmse", "rmse_log", "delta1", "delta2", "delta3")
SCALINGS = ("median", "global", "none")
DEPTH_SCALE = {"kitti": 256.0, "tum": 5000.0}  # PNG value per m
MAX_DEPTH = {"kitti": 80.0, "tum": 10.0}  # m, default cap per layout (KITTI: monodepth2's 80 m)
MIN_DEPTH = 1e-3  # m (monodepth2)
DEPTH_SUFFIXES = (".png", ".npy")


def compute_errors(gt: np.ndarray, est: np.ndarray) -> dict[str, float]:
    """The seven depth errors of matched positive depths.

    Args:
        gt: `(P,)` ground-truth depths (m) of the valid pixels, all > 0.
        est: `(P,)` estimated depths (m) of the same pixels, all > 0 (scaled and clipped).

    Returns:
        `abs_rel` mean |gt - est| / gt, `sq_rel` mean (gt - est)^2 / gt, `rmse` (m), `rmse_log`
        (RMSE of log depths) and `delta1..3`, the fraction of pixels with
        `max(gt / est, est / gt) < 1.25, 1.25^2, 1.25^3`.
    """
    gt, est = np.asarray(gt, np.float64), np.asarray(est, np.float64)
    thresh = np.maximum(gt / est, est / gt)
    diff = gt - est
    return {
        "abs_rel": float(np.mean(np.abs(diff) / gt)),
        "sq_rel": float(np.mean(diff**2 / gt)),
        "rmse": float(np.sqrt(np.mean(diff**2))),
        "rmse_log": float(np.sqrt(np.mean((np.log(gt) - np.log(est)) ** 2))),
        "delta1": float(np.mean(thresh < 1.25)),
        "delta2": float(np.mean(thresh < 1.25**2)),
        "delta3": float(np.mean(thresh < 1.25**3)),
    }


def valid_mask(gt: np.ndarray, min_depth: float = MIN_DEPTH, max_depth: float = MAX_DEPTH["kitti"]) -> np.ndarray:
    """`(H, W)` bool: pixels with ground truth inside `(min_depth, max_depth)` (0 = no depth)."""
    gt = np.asarray(gt)
    return np.isfinite(gt) & (gt > min_depth) & (gt < max_depth)


def median_scale(gt: np.ndarray, est: np.ndarray) -> float:
    """`median(gt) / median(est)` of matched depths: the factor that median scaling applies."""
    m = float(np.median(est))
    if not m > 0:
        raise ValueError(f"the estimate's median depth at the valid pixels is {m}; expected positive depth")
    return float(np.median(gt)) / m


def depth_errors(gts, ests, *, scaling: str = "median", min_depth: float = MIN_DEPTH,
                 max_depth: float = MAX_DEPTH["kitti"], names=None) -> dict:
    """Depth metrics of a set of images (the protocol in the module docstring).

    Args:
        gts: sequence of `(H, W)` ground-truth depth maps (m), 0 where unknown.
        ests: sequence of `(H, W)` estimated depth maps (m, or up to scale), same shapes.
        scaling: `median` (per image), `global` (one factor for the set) or `none`.
        min_depth, max_depth: valid ground-truth range and the clip of the estimate (m).
        names: optional name of each image, for messages and `per_image`.

    Returns:
        The seven `METRICS` (means over images) and `scaling`, `scale` (the global factor;
        1 for `none`, the median of the per-image factors for `median`), `scale_std`,
        `min_depth`, `max_depth`, `n_images`, `n_pixels`, `per_image` (name, metrics, scale,
        n_pixels of each image) and `warnings` (images without any valid pixel, skipped).

    Raises:
        ValueError: mismatched shapes, a non-finite estimate, no valid pixel in the whole set.
    """
    if scaling not in SCALINGS:
        raise ValueError(f"scaling {scaling!r}: expected one of {', '.join(SCALINGS)}")
    if not 0 <= min_depth < max_depth:
        raise ValueError(f"depth range {min_depth}..{max_depth} m: expected 0 <= min_depth < max_depth")
    gts, ests = list(gts), list(ests)
    names = list(names) if names is not None else [f"image {i}" for i in range(len(gts))]
    if len(gts) != len(ests):
        raise ValueError(f"{len(gts)} ground-truth maps but {len(ests)} estimates")
    pairs, warnings = [], []
    for name, gt, est in zip(names, gts, ests):
        gt, est = np.asarray(gt, np.float64), np.asarray(est, np.float64)
        if gt.shape != est.shape:
            raise ValueError(f"{name}: estimate is {_hw(est)} but ground truth is {_hw(gt)}; expected the same size")
        mask = valid_mask(gt, min_depth, max_depth)
        if not mask.any():
            warnings.append(f"{name}: no ground-truth depth in {min_depth:g}..{max_depth:g} m; skipped")
            continue
        e = est[mask]
        if not np.isfinite(e).all():
            raise ValueError(f"{name}: the estimate has non-finite depth at {int((~np.isfinite(e)).sum())} valid pixels")
        pairs.append((name, gt[mask], e))
    if not pairs:
        raise ValueError(f"no ground-truth depth in {min_depth:g}..{max_depth:g} m in any of {len(gts)} images")

    if scaling == "global":
        try:
            g = median_scale(np.concatenate([p[1] for p in pairs]), np.concatenate([p[2] for p in pairs]))
        except ValueError as err:
            raise ValueError(f"global median scaling: {err}") from None
    per_image = []
    for name, gt, est in pairs:
        if scaling == "median":
            try:
                s = median_scale(gt, est)
            except ValueError as err:
                raise ValueError(f"{name}: {err}") from None
        else:
            s = g if scaling == "global" else 1.0
        errs = compute_errors(gt, np.clip(est * s, min_depth, max_depth))
        per_image.append({"name": str(name), **errs, "scale": s, "n_pixels": int(gt.size)})
    scales = np.array([p["scale"] for p in per_image])
    return {
        **{k: float(np.mean([p[k] for p in per_image])) for k in METRICS},
        "scaling": scaling,
        "scale": float(np.median(scales)),
        "scale_std": float(np.std(scales)),
        "min_depth": float(min_depth),
        "max_depth": float(max_depth),
        "n_images": len(per_image),
        "n_pixels": int(sum(p["n_pixels"] for p in per_image)),
        "per_image": per_image,
        "warnings": warnings,
    }


class DepthScore:
    """A `depth_sink` for `adapt_sequence` that scores each frame's depth as it comes.

    Each frame's estimate (network units, at the model's resolution) is resized to the true
    depth's size (nearest) and scored with per-image median scaling (`depth_errors`); only the
    per-image errors are kept, so memory does not grow with the images. Frames without valid
    true depth are skipped and counted.
    """

    def __init__(self, seq, *, min_depth: float = MIN_DEPTH, max_depth: float = MAX_DEPTH["kitti"]):
        if not seq.has_depth:
            raise ValueError(f"sequence {seq.name}: no true depth to score against")
        self.seq, self.min_depth, self.max_depth = seq, min_depth, max_depth
        self.per_image: list[dict] = []
        self.skipped = 0

    def __call__(self, i: int, depth) -> None:
        import cv2

        gt = self.seq.load_depth(i)
        est = np.asarray(depth, np.float32)
        if est.shape != gt.shape:
            est = cv2.resize(est, (gt.shape[1], gt.shape[0]), interpolation=cv2.INTER_NEAREST)
        est = np.where(np.isfinite(est) & (est > 0), est, self.min_depth)
        if not valid_mask(gt, self.min_depth, self.max_depth).any():
            self.skipped += 1
            return
        r = depth_errors([gt], [est], scaling="median", min_depth=self.min_depth, max_depth=self.max_depth)
        self.per_image.append({k: r[k] for k in METRICS} | {"scale": r["scale"]})

    def result(self) -> dict:
        """The `METRICS` as means over the scored frames, with the protocol, counts and scales."""
        if not self.per_image:
            return {"protocol": protocol("median", self.min_depth, self.max_depth), "n_images": 0,
                    "skipped": self.skipped}
        scales = np.array([p["scale"] for p in self.per_image])
        return {**{k: float(np.mean([p[k] for p in self.per_image])) for k in METRICS},
                "protocol": protocol("median", self.min_depth, self.max_depth), "n_images": len(self.per_image),
                "skipped": self.skipped, "scale": float(np.median(scales)), "scale_std": float(np.std(scales))}


def _hw(a: np.ndarray) -> str:
    return "x".join(str(d) for d in a.shape)


def read_depth_file(path: str | os.PathLike, fmt: str = "kitti") -> np.ndarray:
    """Reads a depth map: a 16-bit PNG in the `fmt` convention or a `.npy` float array.

    Args:
        path: `.png` (`round(depth * 256)` for kitti, `* 5000` for tum; 0 = no depth) or `.npy`
            of shape `(H, W)`, `(H, W, 1)` or `(1, H, W)` in m.
        fmt: `kitti` or `tum` (PNG only).

    Returns:
        `(H, W)` float32 depth (m), 0 where unknown.

    Raises:
        FileNotFoundError: no such file.
        ValueError: naming the file: not a 16-bit single-channel PNG, not a 2-D float array.
    """
    path = Path(path)
    if fmt not in DEPTH_SCALE:
        raise ValueError(f"depth format {fmt!r}: expected one of {', '.join(DEPTH_SCALE)}")
    if path.suffix.lower() != ".npy":
        return image_io.read_depth(path, DEPTH_SCALE[fmt])
    if not path.is_file():
        raise FileNotFoundError(2, "depth file not found", str(path))
    try:
        a = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as e:
        raise ValueError(f"{path}: not a readable .npy array ({str(e).splitlines()[0]}); expected (H, W) float depth") from None
    if a.ndim == 3 and a.shape[-1] == 1:
        a = a[..., 0]
    elif a.ndim == 3 and a.shape[0] == 1:
        a = a[0]
    if a.ndim != 2 or not np.issubdtype(a.dtype, np.number):
        raise ValueError(f"{path}: array of {a.dtype} with shape {a.shape}; expected (H, W) float depth in m")
    return a.astype(np.float32)


def match_files(gt_dir: str | os.PathLike, est_dir: str | os.PathLike) -> list[tuple[str, Path, Path]]:
    """`(stem, gt_file, est_file)` for every depth file in `gt_dir`, matched by name stem.

    Ground-truth files are the `.png` / `.npy` files of `gt_dir`; each needs an estimate with the
    same stem in `est_dir` (`.npy` preferred over `.png` when both exist). Estimate files with no
    ground truth (such as `jaxvo depth`'s `*_disp.png`) are ignored.

    Raises:
        FileNotFoundError: a directory, or the estimate of a ground-truth file, is missing.
        ValueError: no depth files in `gt_dir`, or two ground-truth files share a stem.
    """
    gt_dir, est_dir = Path(gt_dir), Path(est_dir)
    for d, what in ((gt_dir, "ground-truth depth directory"), (est_dir, "estimated depth directory")):
        if not d.is_dir():
            raise FileNotFoundError(2, f"no such {what}", str(d))
    gts = sorted((p for p in gt_dir.iterdir() if p.suffix.lower() in DEPTH_SUFFIXES and p.is_file()), key=_natural_key)
    if not gts:
        raise ValueError(f"{gt_dir}: no depth files ({', '.join(DEPTH_SUFFIXES)})")
    out, seen = [], {}
    for g in gts:
        if g.stem in seen:
            raise ValueError(f"{g}: same name stem as {seen[g.stem]}; expected one ground-truth file per image")
        seen[g.stem] = g
        est = next((est_dir / f"{g.stem}{s}" for s in (".npy", ".png") if (est_dir / f"{g.stem}{s}").is_file()), None)
        if est is None:
            raise FileNotFoundError(2, f"no estimate for ground truth {g.name} (expected {g.stem}.npy or {g.stem}.png)",
                                    str(est_dir / f"{g.stem}.npy"))
        out.append((g.stem, g, est))
    return out


def evaluate_depth_dirs(gt_dir, est_dir, *, fmt: str = "kitti", scaling: str = "median",
                        min_depth: float = MIN_DEPTH, max_depth: float | None = None) -> dict:
    """Reads matched depth files of two directories and returns `depth_errors` of them.

    Args:
        gt_dir: ground-truth depth PNGs (or `.npy`).
        est_dir: estimates with the same name stems (`.npy` or PNG in the same convention).
        fmt: PNG convention, `kitti` (m x 256) or `tum` (m x 5000).
        scaling: `median`, `global` or `none`.
        min_depth: m.
        max_depth: m; default `MAX_DEPTH[fmt]` (80 m for KITTI, 10 m for TUM).

    Returns:
        `depth_errors`' dict, plus `protocol`, `depth_format`, `gt_dir` and `est_dir`.
    """
    max_depth = MAX_DEPTH.get(fmt, 80.0) if max_depth is None else float(max_depth)
    gts, ests, names = [], [], []
    for _, g, e in match_files(gt_dir, est_dir):
        gt, est = read_depth_file(g, fmt), read_depth_file(e, fmt)
        if gt.shape != est.shape:
            raise ValueError(f"{e}: estimate is {_hw(est)} but ground truth {g} is {_hw(gt)}; expected the same size")
        gts.append(gt)
        ests.append(est)
        names.append(str(e))
    r = depth_errors(gts, ests, scaling=scaling, min_depth=min_depth, max_depth=max_depth, names=names)
    return {"protocol": protocol(scaling, min_depth, max_depth), "depth_format": fmt,
            "gt_dir": str(gt_dir), "est_dir": str(est_dir), **r}


def protocol(scaling: str, min_depth: float, max_depth: float) -> str:
    """The protocol in words, as printed and stored in the JSON."""
    how = {"median": "per-image median scaling", "global": "one global median scale",
           "none": "no scaling"}[scaling]
    return (f"depth errors (Eigen / monodepth2 compute_errors), {how}, gt in {min_depth:g}..{max_depth:g} m, "
            f"estimate clipped to it, mean over images")


def format_depth_table(r: dict) -> str:
    """Readable lines of an `evaluate_depth_dirs` result (no trailing newline)."""
    scale = {"median": f"per image, median {r['scale']:.4g} (std {r['scale_std']:.3g})",
             "global": f"{r['scale']:.4g} for all images", "none": "1"}[r["scaling"]]
    head = " ".join(f"{k:>9s}" for k in METRICS)
    vals = " ".join(f"{r[k]:9.4f}" for k in METRICS)
    return "\n".join([f"protocol : {r['protocol']}",
                      f"scaling  : {r['scaling']} (scale {scale})",
                      f"images   : {r['n_images']} ({r['n_pixels']} valid pixels)",
                      "", head, vals])
