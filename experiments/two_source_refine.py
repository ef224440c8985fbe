"""Offline probe (issue 12, ninth session): the three-level pose refinement against two source
frames instead of one.

`jaxvo.geometry.refine` refines `T_{t-1 <- t}` against the adjacent frame only. This refines it
against frames t - 1 and t - 2 together, the second through the older pair's pose held fixed
(`T_{t-2 <- t} = T_{t-2 <- t-1} T_{t-1 <- t}`, each source with its own brightness gain and
offset, the lateral translation kept as in the shipped setting): a wider baseline for the
rotation, and the target's depth ties the two translations' scale. Inputs are a run without
refinement that saved its depths, and the one-source three-level refinement of the same run
(for the older pair's pose, so that the pairs are independent and vmapped):

    jaxvo adapt --seq 09 --data ~/.cache/jaxvo/synth/town_photo-seed0-64x192-n600-r1 \
        --ckpt jaxvo/pretrained/mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_anchor_ground_online-town_sunny.npz \
        --online meta --set adapt.depth_scale_anchor=0.0 --set adapt.refine_levels=0 --set adapt.ground_attitude=off \
        --save-depth --out RUN
    python experiments/two_source_refine.py RUN SEQDIR GT ONE_SOURCE.txt OUT.txt 86.68,173.36

where ONE_SOURCE.txt is RUN's poses refined by `jaxvo.geometry.refine.refine_pose(levels=3)`
pair by pair (computed and written there when the file does not exist). Prints t_err /
r_err of OUT.txt against GT with the given segment lengths (jaxvo eval).
"""
import functools
import glob
import json
import subprocess
import sys
import time
from pathlib import Path

import cv2
import jax
import jax.numpy as jnp
import numpy as np

from jaxvo.geometry import sampling, se3, warp
from jaxvo.geometry.intrinsics import scale_intrinsics
from jaxvo.geometry.refine import refine_pose, solve_spd

run, seqdir, gt, ref1, out_path, lengths = sys.argv[1:7]
w_old = 1.0  # weight of the older source's residuals
S = 2
NP = 6 + 2 * S

def load(path):
    x = np.loadtxt(path).reshape(-1, 3, 4)
    T = np.tile(np.eye(4), (len(x), 1, 1))
    T[:, :3] = x
    return T


def rel_of(T):
    return np.einsum("nij,njk->nik", np.linalg.inv(T[:-1]), T[1:]).astype(np.float32)


rel = rel_of(load(f"{run}/poses_kitti.txt"))       # network poses (start)
files = sorted(glob.glob(f"{seqdir}/image_2/*.png"))
imgs = np.stack([cv2.cvtColor(cv2.imread(f), cv2.COLOR_BGR2RGB) for f in files]).astype(np.float32) / 255
dep = np.stack([cv2.imread(f, cv2.IMREAD_UNCHANGED) for f in sorted(glob.glob(f"{run}/depth/*.png"))]).astype(np.float32) / 256
dep = np.maximum(dep, 1e-3)[..., None]
P = [l for l in open(f"{seqdir}/calib.txt") if l.startswith("P2") or l.startswith("P0")][0].split()[1:]
K = np.array(P, np.float32).reshape(3, 4)[:, :3]
n = len(rel)
if not Path(ref1).exists():  # the one-source three-level refinement of the run, pair by pair
    one = jax.jit(jax.vmap(functools.partial(refine_pose, levels=3, translation=(False, True, True)),
                           in_axes=(0, 0, 0, 0, None)))  # the shipped setting: lateral kept
    chunks = [np.arange(i, min(i + 50, n)) for i in range(0, n, 50)]
    rel1 = np.concatenate([np.asarray(one(imgs[j + 1], imgs[j], dep[j + 1], rel[j], K)) for j in chunks])
    W1 = [np.eye(4)]
    for r in rel1:
        W1.append(W1[-1] @ r)
    np.savetxt(ref1, np.stack(W1)[:, :3].reshape(-1, 12))
rel1 = rel_of(load(ref1))  # one-source refined: the older pair's fixed pose

def residuals(p, target, sources, depth, T0, F, K):
    T = se3.compose(T0, se3.pose_vec_to_matrix(p[:6]))
    rs, vs = [], []
    for k in range(S):
        Tk = se3.compose(F[k], T)
        coords, front = warp.source_coords(depth[None], Tk[None], K[None])
        smp, inside = sampling.bilinear_sample(sources[k][None], coords)
        valid = jnp.broadcast_to((inside & front)[0].astype(target.dtype), target.shape)
        wk = 1.0 if k == 0 else w_old
        r = (jnp.exp(p[6 + 2 * k]) * smp[0] + p[7 + 2 * k] - target) * valid * wk
        rs.append(r.reshape(-1)); vs.append(valid.reshape(-1))
    return jnp.concatenate(rs), jnp.concatenate(vs)

def level(target, sources, depth, T0, F, K, iters=8, huber=0.02):
    free = jnp.ones(NP).at[3].set(0.0)  # lateral kept
    fn = lambda p: residuals(p, target, sources, depth, T0, F, K)
    def with_aux(p):
        r, v = fn(p); return r, (r, v)
    def cost(r):
        a = jnp.abs(r); return jnp.sum(jnp.where(a < huber, 0.5 * a**2, huber * (a - 0.5 * huber)))
    def step(c, _):
        p, best, lam = c
        J, (r, v) = jax.jacfwd(with_aux, has_aux=True)(p)
        J = J * free
        w = jnp.where(jnp.abs(r) < huber, 1.0, huber / jnp.maximum(jnp.abs(r), 1e-12)) * v
        H = (J * w[:, None]).T @ J; g = (J * w[:, None]).T @ r
        H = H + lam * jnp.diag(jnp.diag(H)) + 1e-9 * jnp.eye(NP)
        new = p - solve_spd(H, g) * free
        cn = cost(fn(new)[0]); ok = jnp.isfinite(cn) & (cn <= best)
        return (jnp.where(ok, new, p), jnp.where(ok, cn, best), jnp.where(ok, lam * 0.1, lam * 10.0)), None
    p0 = jnp.zeros(NP)
    (p, _, _), _ = jax.lax.scan(step, (p0, cost(fn(p0)[0]), jnp.float32(1e-3)), None, length=iters)
    return se3.compose(T0, se3.pose_vec_to_matrix(p[:6]))

def refine(target, sources, depth, T0, F, K, levels=3):
    pyr = [(target, sources, 1.0 / jnp.maximum(depth, 1e-3), K)]
    for _ in range(levels - 1):
        t, s_, inv, k = pyr[-1]
        pyr.append((sampling.area_downsample(t, 2), sampling.area_downsample(s_, 2), sampling.area_downsample(inv, 2),
                    scale_intrinsics(k, 0.5, 0.5)))
    T = T0
    for t, s_, inv, k in reversed(pyr):
        T = level(t, s_, 1.0 / inv, T, F, k)
    return T

f = jax.jit(jax.vmap(refine, in_axes=(0, 0, 0, 0, 0, None)))
# pair j (frames j -> j+1): target j+1, sources j (adjacent) and j-1 with F = T_{j-1<-j} (fixed)
out = [rel1[0]]  # the first pair has no older source: its one-source refined pose
idx = np.arange(1, n)
t0 = time.time()
for i in range(0, len(idx), 50):
    j = idx[i:i + 50]
    tgt = imgs[j + 1]; srcs = np.stack([imgs[j], imgs[j - 1]], 1)
    F = np.stack([np.tile(np.eye(4, dtype=np.float32), (len(j), 1, 1)), rel1[j - 1]], 1)
    out.extend(np.asarray(f(tgt, srcs, dep[j + 1], rel[j], F, K)))
W = [np.eye(4)]
for r in out:
    W.append(W[-1] @ r)
np.savetxt(out_path, np.stack(W)[:, :3].reshape(-1, 12))
m = json.loads(subprocess.run([sys.executable, "-m", "jaxvo", "eval", "--gt", gt, "--est", out_path, "--lengths", lengths,
                               "--json"], capture_output=True, text=True).stdout)
print(f"{out_path}: t_err {m['t_err']:.2f} r_err {m['r_err']:.2f}  ({time.time()-t0:.0f}s)")
