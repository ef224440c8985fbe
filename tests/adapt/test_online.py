"""Online adaptation: every mode end to end, causality, state threading, interruption, the
non-finite guard, trace-once and the CLI.

The network is the `tiny` config narrowed to 16x32 with 2-channel layers and one loss scale
(the multi-scale sum is tested in tests/losses): it keeps every part (ConvLSTM, aligned LN,
MaskNet) and compiles the exact meta-gradient in about a minute on a shared 2-core CPU (one
scale halves the compile: 107 -> 57 s). Compiled steps are shared through module-scoped
fixtures, so each (mode, meta-gradient) compiles once for the whole file.
"""

import dataclasses
import json
import types

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxvo import config
from jaxvo.data import open_sequence, window_starts
from jaxvo.data.synth import ensure_dataset
from jaxvo.eval import read_kitti, read_tum
from jaxvo.meta.online import init_online_state, make_step, run_time_config
from jaxvo.run.adapt import adapt_sequence
from jaxvo.nets import model

CFG = dataclasses.replace(config.micro(), name="tiny-micro")
FRAMES = 12
N = CFG.model.window_len
S = config.adapt_stride(CFG)  # the default: N - 1, disjoint pairs
WINDOWS = len(window_starts(FRAMES, N, stride=S))
MODES = [("none", False), ("naive", False), ("meta", False), ("meta", True)]


class Altered:
    """A sequence whose frame `i` is `fn(i, image)`; everything else is the original's."""

    def __init__(self, seq, fn):
        self._seq, self._fn = seq, fn

    def __getattr__(self, name):
        return getattr(self._seq, name)

    def load_image(self, i):
        return self._fn(i, self._seq.load_image(i))


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    root = ensure_dataset("town_fog", seqs=["09"], frames=FRAMES, size=(CFG.model.height, CFG.model.width),
                          seed=0, root=tmp_path_factory.mktemp("synth"), workers=1)
    graphdef, params, stats = model.init(jax.random.PRNGKey(0), CFG.model)
    return types.SimpleNamespace(root=root, seq=open_sequence("09", data_root=root), graphdef=graphdef,
                                 params=params, stats=stats)


@pytest.fixture(scope="module")
def steps(world):
    cache = {}

    def get(online, first_order=False, cfg=CFG):
        key = (online, first_order, cfg)
        if key not in cache:
            cache[key] = make_step(world.graphdef, cfg, online=online, first_order=first_order)
        return cache[key]

    return get


@pytest.fixture(scope="module")
def adapt(world, steps, tmp_path_factory):
    """`adapt(online, first_order, seq=None, cfg=CFG, out=None) -> (metrics, kitti poses, out_dir)`; plain runs cached."""
    cache = {}

    def run(online, first_order=False, seq=None, cfg=CFG, out=None):
        key = (online, first_order, cfg)
        if seq is None and key in cache:
            return cache[key]
        out = out or tmp_path_factory.mktemp(f"{online}{'_fo' if first_order else ''}")
        m = adapt_sequence(seq or world.seq, cfg, world.graphdef, world.params, world.stats, online=online,
                           first_order=first_order, out_dir=out, step=steps(online, first_order, cfg),
                           progress=False)
        result = (m, read_kitti(out / "poses_kitti.txt"), out)
        if seq is None:
            cache[key] = result
        return result

    return run


@pytest.mark.parametrize("online,first_order", MODES)
def test_adapt_writes_one_pose_per_frame_and_metrics(adapt, world, online, first_order):
    m, est, out = adapt(online, first_order)
    assert est.shape == (FRAMES, 4, 4) and np.all(np.isfinite(est))
    np.testing.assert_allclose(est[0], np.eye(4), atol=1e-12)
    tum = read_tum(out / "poses_tum.txt")
    np.testing.assert_allclose(tum.stamps, world.seq.stamps, atol=1e-6)
    saved = json.loads((out / "metrics.json").read_text())
    assert saved == json.loads(json.dumps(m, default=float))  # metrics.json holds the returned dict
    assert saved["frames"] == FRAMES and saved["windows"] == WINDOWS
    assert saved["online"] == online
    assert saved["first_order"] == (first_order if online == "meta" else None)
    assert saved["fps"] > 0 and saved["compile_s"] >= 0 and saved["nonfinite_skips"] == 0
    assert saved["align"] == "scale" and "NON-STANDARD" in saved["protocol"]
    if online != "none":
        assert saved["optimizer"] == "sgd" and len(saved["update_norm"]) == WINDOWS - (online == "meta")
        assert all(np.isfinite(saved["update_norm"])) and saved["update_norm_median"] > 0
    if online == "meta":
        ratio = np.asarray(saved["inner_over_update"])
        assert len(ratio) == WINDOWS - 1 and np.all(ratio > 0) and np.all(np.isfinite(ratio))
    assert np.isfinite(saved["t_err"]) and np.isfinite(saved["r_err"]) and np.isfinite(saved["ate_rmse"])


def test_only_the_exact_meta_step_compiles_with_its_cpu_options(steps):
    """`runtime.step_compiler_options`: on CPU the exact meta step's program gets XLA options of
    its own (part of its cache key, too); the other steps keep XLA's defaults. The exact step's
    results under them are what the tests above check."""
    exact, fo, naive = steps("meta", False), steps("meta", True), steps("naive")
    assert exact.jit_kwargs["compiler_options"] == {"xla_cpu_use_fusion_emitters": False}
    assert exact.parts["compiler_options"] == exact.jit_kwargs["compiler_options"]
    assert "compiler_options" not in fo.jit_kwargs and "compiler_options" not in naive.jit_kwargs
    assert fo.parts["compiler_options"] == {} == naive.parts["compiler_options"]


def test_adaptation_changes_the_estimate(adapt):
    frozen, naive, meta = adapt("none")[1], adapt("naive")[1], adapt("meta", True)[1]
    assert not np.allclose(frozen, naive, atol=1e-7) and not np.allclose(frozen, meta, atol=1e-7)


@pytest.mark.parametrize("online,first_order", MODES)
def test_pose_of_frame_t_ignores_later_frames(adapt, world, online, first_order):
    """Causality: the pose of frame t is fixed before frames t+1.. are seen (as input or by an update).
    t is the newest frame of a window: with stride s > 1 a window's older poses are written with
    its newest frames in view (inference latency, docs/adapt.md), but never after an update on them."""
    starts = window_starts(FRAMES, N, stride=S)
    t = int(max(s + N - 1 for s in starts if s + N - 1 <= 7))
    noise = np.random.default_rng(1)

    def scramble(i, img):
        return noise.integers(0, 256, img.shape, dtype=np.uint8) if i > t else img

    _, base, _ = adapt(online, first_order)
    _, est, _ = adapt(online, first_order, seq=Altered(world.seq, scramble))
    np.testing.assert_allclose(est[: t + 1], base[: t + 1], rtol=0, atol=1e-9)
    assert not np.allclose(est[t + 1:], base[t + 1:], atol=1e-6)


def test_meta_with_zero_learning_rates_reproduces_the_frozen_stream(adapt):
    """State threading: with no update (lr = inner lr = 0) meta carries exactly the stream states
    of the frozen run (the inner forward's state on D_i is S_{i+1}, where the outer forward on
    D_{i+1} = W_t starts), so it predicts the frozen run's poses."""
    cfg = config.override(CFG, ["adapt.lr=0.0", "meta.inner_lr=0.0"])
    _, frozen, _ = adapt("none")
    _, est, _ = adapt("meta", True, cfg=cfg)
    # The frames of complete windows. The tail frames after the last complete window (stride > 1)
    # come from one extra forward that starts from the carried state, which in meta is the state
    # before the last window, not after it: they differ from the frozen run's (noted, issue 13).
    last = int(window_starts(FRAMES, N, stride=S)[-1]) + N
    np.testing.assert_allclose(est[:last], frozen[:last], rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize("stride", [1, 2])
def test_every_frame_gets_a_pose_at_each_stride(adapt, stride):
    cfg = config.override(CFG, [f"adapt.stride={stride}"])  # stride 2: windows 0,2,..,8, frame 11 from the tail
    m, est, _ = adapt("none", cfg=cfg)
    assert est.shape == (FRAMES, 4, 4) and np.all(np.isfinite(est)) and m["stride"] == stride
    assert m["windows"] == len(window_starts(FRAMES, N, stride=stride))


def test_tum_sequence_is_evaluated_by_stamps(adapt, tmp_path_factory):
    from jaxvo.data.synth import open_synth

    seq = open_synth("room_handheld", "00", frames=40, size=(CFG.model.height, CFG.model.width), seed=0,
                     root=tmp_path_factory.mktemp("tum"), workers=1)  # 30 Hz: 1.3 s, some 1 s RPE pairs
    m, est, out = adapt("none", seq=seq)
    assert seq.kind == "tum" and m["eval"]["format"] == "tum" and m["align"] == "scale"
    assert np.isfinite(m["rpe_trans_rmse"]) and np.isfinite(m["ate_rmse"]) and "t_err" not in m
    np.testing.assert_allclose(read_tum(out / "poses_tum.txt").stamps, seq.stamps, atol=1e-6)


def test_interrupted_run_keeps_every_pose_so_far(adapt, world, tmp_path):
    k = 8

    def fail(i, img):
        if i == k:
            raise RuntimeError("camera unplugged")
        return img

    with pytest.raises(RuntimeError, match="camera unplugged"):
        adapt("naive", seq=Altered(world.seq, fail), out=tmp_path)
    out = tmp_path
    # Every window that ends before frame k was estimated: poses up to the last such window's end.
    starts = window_starts(FRAMES, N, stride=S)
    kept = int(max(s + N - 1 for s in starts if s + N - 1 < k)) + 1
    est, tum = read_kitti(out / "poses_kitti.txt"), read_tum(out / "poses_tum.txt")
    assert len(est) == kept and len(tum.poses) == kept and np.all(np.isfinite(est))
    np.testing.assert_allclose(tum.stamps, world.seq.stamps[:kept], atol=1e-6)
    _, full, _ = adapt("naive")
    np.testing.assert_allclose(est, full[:kept], atol=1e-9)
    assert not (out / "metrics.json").exists()


@pytest.mark.parametrize("online,first_order", [("naive", False), ("meta", True)])
def test_killed_run_resumes_to_the_uninterrupted_poses_bit_for_bit(adapt, world, steps, tmp_path, online, first_order):
    starts = window_starts(FRAMES, N, stride=S)
    every = 2
    # A random window never completes (fixed seed: reproducible); the latest save is at or before
    # it, so the resumed run may redo windows whose poses were already written, and the tail.
    kill = int(np.random.default_rng(len(online)).integers(every + 1, len(starts)))
    newest = int(starts[kill]) + N - 1

    def fail(i, img):
        if i == newest:
            raise RuntimeError("killed")
        return img

    def run(seq, **kw):
        return adapt_sequence(seq, CFG, world.graphdef, world.params, world.stats, online=online,
                              first_order=first_order, out_dir=tmp_path, step=steps(online, first_order),
                              progress=False, checkpoint_every=every, **kw)

    with pytest.raises(RuntimeError, match="killed"):
        run(Altered(world.seq, fail))
    saved = sorted(int(p.name) for p in (tmp_path / "state").iterdir() if p.name.isdigit())
    assert saved[-1] == kill // every * every, (kill, saved)
    written = len(read_kitti(tmp_path / "poses_kitti.txt"))
    assert written == 1 + kill * S and written >= 1 + saved[-1] * S  # the resume cuts what follows the save
    m = run(world.seq, resume=True)
    full_m, _, full_out = adapt(online, first_order)
    for name in ("poses_kitti.txt", "poses_tum.txt"):
        assert (tmp_path / name).read_bytes() == (full_out / name).read_bytes(), (name, kill)
    assert m["resumed_at"] == [saved[-1]] and m["frames"] == FRAMES
    for key in ("loss_mean", "update_norm", "t_err", "r_err", "nonfinite_skips"):
        assert m[key] == full_m[key], key


def test_resume_with_other_settings_is_refused_naming_the_fields(world, steps, tmp_path):
    m = adapt_sequence(world.seq, CFG, world.graphdef, world.params, world.stats, online="naive", out_dir=tmp_path,
                       step=steps("naive"), progress=False, checkpoint_every=2, info={"ckpt": "model-a"})
    other = config.override(CFG, ["adapt.lr=0.5"])
    # Refused before anything is compiled or written.
    with pytest.raises(ValueError, match=r"adapt\.lr: [0-9.e-]+ \(run\) != 0\.5 \(requested\)"):
        adapt_sequence(world.seq, other, world.graphdef, world.params, world.stats, online="naive",
                       out_dir=tmp_path, progress=False, resume=True, info={"ckpt": "model-a"})
    with pytest.raises(ValueError, match=r"data\.ckpt: 'model-a' \(run\) != 'model-b'.*data\.online: 'naive' \(run\) != 'meta'"):
        adapt_sequence(world.seq, CFG, world.graphdef, world.params, world.stats, online="meta",
                       out_dir=tmp_path, progress=False, resume=True, info={"ckpt": "model-b"})
    assert len(read_kitti(tmp_path / "poses_kitti.txt")) == m["frames"]  # the refused resumes lost nothing


def _window(seq, start, value=None):
    from jaxvo.data import load_window

    w = load_window(seq, np.arange(start, start + N), (CFG.model.height, CFG.model.width))
    images = w["images"] if value is None else np.full_like(w["images"], value)
    return {"images": jnp.asarray(images)[None], "K": jnp.asarray(w["K"])[None]}


def test_nonfinite_window_skips_the_update_and_keeps_params(world, steps):
    step = steps("naive")
    state = init_online_state(world.params, world.stats, CFG, online="naive")
    state, _ = step(state, _window(world.seq, 0))
    before = jax.tree.map(np.asarray, state.params)
    state, out = step(state, _window(world.seq, 1, np.nan))
    assert int(state.skips) == 1 and not np.isfinite(float(out["loss"]))
    jax.tree.map(np.testing.assert_array_equal, jax.tree.map(np.asarray, state.params), before)
    state, out = step(state, _window(world.seq, 2))
    assert int(state.skips) == 1 and np.isfinite(float(out["loss"]))
    leaves = jax.tree.leaves(state.params)
    assert all(np.all(np.isfinite(x)) for x in leaves)
    assert any(not np.array_equal(x, y) for x, y in zip(leaves, jax.tree.leaves(before)))


@pytest.mark.parametrize("online,first_order", [("naive", False), ("meta", True)])
def test_nan_frame_is_skipped_counted_and_the_stream_recovers(adapt, world, online, first_order):
    """A NaN frame k spoils the windows that contain it (naive: each such window; meta: each task
    pair (D_i, D_{i+1}) with one of them, i.e. one more)."""
    k = 5
    starts = window_starts(FRAMES, N, stride=S)
    spoiled = int(np.sum((starts <= k) & (k < starts + N)))
    skips = spoiled + (online == "meta")

    def spoil(i, img):
        return np.full(img.shape, np.nan, np.float32) if i == k else img

    m, est, _ = adapt(online, first_order, seq=Altered(world.seq, spoil))
    assert m["nonfinite_skips"] == skips and m["nonfinite_poses"] > 0
    assert est.shape == (FRAMES, 4, 4) and np.all(np.isfinite(est))
    assert np.isfinite(m["loss_mean"]) and np.isfinite(m["t_err"])


def test_step_is_traced_once(adapt, world, steps):
    first, _, _ = adapt("naive")
    again, _, _ = adapt("naive", seq=Altered(world.seq, lambda i, img: img))  # same step, no retrace
    assert again["frames"] == FRAMES and again["compile_s"] < max(first["compile_s"], 0.5)
    step = steps("none")
    state = init_online_state(world.params, world.stats, CFG, online="none")
    size = (CFG.model.height, CFG.model.width, 3)
    # The first trace (a no-op when another test of this worker traced it), then a second shape.
    state, _ = step(state, {"images": jnp.zeros((1, N, *size)), "K": jnp.eye(3)[None]})
    with pytest.raises(AssertionError, match="traced > 1"):
        step(state, {"images": jnp.zeros((1, N + 1, *size)), "K": jnp.eye(3)[None]})


def test_cli_json(world, tmp_path, capsys):
    from jaxvo.cli import main
    from jaxvo import records
    from jaxvo.train import checkpoint, state as state_lib

    run_dir = tmp_path / "run"
    _, st = state_lib.create(CFG)
    mngr = checkpoint.manager(run_dir)
    checkpoint.save(mngr, st, records.record(CFG))
    mngr.close()
    out = tmp_path / "adapt"
    argv = ["adapt", "--seq", "09", "--data", str(world.root), "--ckpt", str(run_dir), "--online", "none",
            "--out", str(out), "--json", "--no-progress"]
    assert main(argv + ["--save-depth"]) == 0
    printed = json.loads(capsys.readouterr().out)
    saved = json.loads((out / "metrics.json").read_text())
    assert printed == saved
    depth = saved["depth"]  # added after the run: the scale factors and the errors
    from jaxvo.data.image_io import read_depth

    pngs = sorted((out / "depth").glob("*.png"))
    assert [p.stem for p in pngs] == [f"{i:06d}" for i in range(FRAMES)] and depth["frames"] == FRAMES
    d = read_depth(pngs[3], 256.0)
    assert d.shape == (CFG.model.height, CFG.model.width) and np.all(d > 0)
    assert depth["to_metres"] == saved["eval"]["scale"] and 0 < depth["errors"]["abs_rel"] < 10
    assert (out / "depth_preview.png").stat().st_size > 0
    assert printed["frames"] == FRAMES and printed["online"] == "none" and printed["ckpt_step"] == int(st.step)
    assert len(read_kitti(out / "poses_kitti.txt")) == FRAMES

    assert main(argv[:-2] + ["--exact", "--no-progress"]) == 2
    assert main(argv + ["--set", "model.window_len=5"]) == 2
    err = capsys.readouterr().err
    assert "--exact applies to --online meta" in err and "only adapt.* and meta.*" in err


def test_a_fourth_rule_is_one_table_entry(adapt, world, tmp_path, monkeypatch):
    """docs/adapt.md, "A new rule": a rule registered in `RULES` (and named in the mode list)
    runs through `make_step`, `init_online_state` and the host loop with nothing else changed.
    The rule here computes the Eq. 2 gradient but never applies it, so theta stays theta_0 and
    its poses and losses are the frozen rule's."""
    from jaxvo.meta import online as online_lib

    def dry_step(state, window, *, task, opt, **_):
        new, out = online_lib._naive_step(state, window, task=task, opt=opt)
        return new._replace(params=state.params, opt_state=state.opt_state), out

    monkeypatch.setitem(online_lib.RULES, "dry", online_lib.Rule(dry_step, learns=True, two_windows=False))
    monkeypatch.setattr(online_lib, "MODES", (*online_lib.MODES, "dry"))
    m = adapt_sequence(world.seq, CFG, world.graphdef, world.params, world.stats, online="dry", out_dir=tmp_path,
                       progress=False)
    frozen, frozen_poses, _ = adapt("none")
    np.testing.assert_allclose(read_kitti(tmp_path / "poses_kitti.txt"), frozen_poses, atol=1e-5)
    np.testing.assert_allclose(m["loss_mean"], frozen["loss_mean"], rtol=1e-5)
    assert m["online"] == "dry" and m["optimizer"] == CFG.adapt.optimizer and m["first_order"] is None
    assert all(u > 0 for u in m["update_norm"])  # the update is computed (and reported), not applied


def test_epipolar_term_runs_online_with_matches_of_each_window(world, tmp_path):
    """With `loss.lambda_e > 0` every run-time window carries its pairs' correspondences into
    the step (meta keeps the previous window's too), and the run writes a pose per frame."""
    cfg = config.override(CFG, ["loss.lambda_e=1.0", "loss.epipolar_matches=8"])
    state = init_online_state(world.params, world.stats, cfg, online="meta")
    assert state.prev["matches"].shape == (1, N - 1, 8, 4)
    m = adapt_sequence(world.seq, cfg, world.graphdef, world.params, world.stats, online="meta", first_order=True,
                       out_dir=tmp_path, progress=False)
    assert m["frames"] == FRAMES and np.isfinite(m["loss_mean"]) and m["nonfinite_skips"] == 0
    assert len(read_kitti(tmp_path / "poses_kitti.txt")) == FRAMES


def test_run_time_epipolar_term_is_the_loss_term_at_run_time_only(world, tmp_path):
    """`adapt.lambda_e` adds the epipolar term to the run-time loss of a model pretrained without
    it: the same run, pose for pose, as `loss.lambda_e` of that weight; and it adds to a pretrained
    `loss.lambda_e`."""
    assert run_time_config(config.override(CFG, ["loss.lambda_e=0.5", "adapt.lambda_e=1.0"])).loss.lambda_e == 1.5
    assert run_time_config(CFG) is CFG
    runs = {}
    for name, sets in (("plain", []), ("loss", ["loss.lambda_e=1.0"]), ("adapt", ["adapt.lambda_e=1.0"])):
        cfg = config.override(CFG, sets + ["loss.epipolar_matches=8"])
        out = tmp_path / name
        m = adapt_sequence(world.seq, cfg, world.graphdef, world.params, world.stats, online="naive", out_dir=out,
                           progress=False)
        runs[name] = (m, read_kitti(out / "poses_kitti.txt"))
    (m_loss, p_loss), (m_adapt, p_adapt) = runs["loss"], runs["adapt"]
    assert m_adapt["lambda_e"] == m_loss["lambda_e"] == 1.0
    np.testing.assert_allclose(p_adapt, p_loss, atol=1e-6)
    np.testing.assert_allclose(m_adapt["loss_mean"], m_loss["loss_mean"], rtol=1e-6)
    assert runs["plain"][0]["lambda_e"] == 0.0 and runs["plain"][0]["loss_mean"] < m_loss["loss_mean"]


def test_gate_skips_the_update_where_the_inner_step_did_not_lower_the_next_loss(world):
    """`adapt.gate` by hand: with `L(theta', D_{i+1})` the ungated step's loss and `L(theta,
    D_{i+1})` the loss at theta from the inner forward's state, the gate shuts exactly where the
    first is not below the second. Shut: theta stays and ("pose") the poses and loss are the
    forward at theta's; open: the step is the ungated step. A small and a huge inner rate give
    both outcomes, so each branch is checked."""
    from jaxvo.geometry import pose_vec_to_matrix
    from jaxvo.meta.online import RULES, feature_beta, online_optimizer
    from jaxvo.meta.task import Task, task_loss

    cfg = config.override(CFG, ["adapt.lr=0.1", "adapt.stride=1"])
    task = Task.bind(world.graphdef, cfg, beta=feature_beta(cfg), carry_index=0)
    opt = online_optimizer(cfg)
    step = jax.jit(lambda st, w, alpha, gate: RULES["meta"].step(st, w, task=task, opt=opt, alpha=alpha,
                                                                 first_order=True, gate=gate), static_argnums=3)
    loss_fn = jax.jit(lambda p, s, w: task_loss(p, s, w, task))
    w0, w1 = _window(world.seq, 0), _window(world.seq, 1)
    state, _ = step(init_online_state(world.params, world.stats, cfg, online="meta"), w0, 0.1, "off")
    _, inner = loss_fn(state.params, state.stream, state.prev)
    base_loss, base = loss_fn(state.params, inner["state"], w1)
    close = lambda a, b: jax.tree.map(lambda x, y: np.testing.assert_allclose(x, y, rtol=1e-5, atol=1e-6), a, b)
    seen = set()
    for alpha in (1e-3, 30.0):
        ungated, out = step(state, w1, alpha, "off")
        shut = not float(out["loss"]) < float(base_loss)
        seen.add(shut)
        for gate in ("update", "pose"):
            new, got = step(state, w1, alpha, gate)
            assert bool(got["gate_shut"]) == shut and not bool(out["gate_shut"])
            close(new.params, state.params if shut else ungated.params)
            if shut and gate == "pose":
                close(got["T_prev_cur"], pose_vec_to_matrix(base["pose"][0]))
                np.testing.assert_allclose(got["loss"], base_loss, rtol=1e-5)
            else:
                close((got["T_prev_cur"], got["loss"]), (out["T_prev_cur"], out["loss"]))
    assert seen == {False, True}


def test_refinement_changes_only_the_written_poses(adapt, world, tmp_path):
    """`adapt.refine_levels` (jaxvo/geometry/refine.py) refines each output pose after the step:
    the losses and updates are the unrefined run's, the poses differ and are finite, and the
    refined step is traced once."""
    cfg = config.override(CFG, ["adapt.refine_levels=2", "adapt.refine_iters=3"])
    plain_m, plain_poses, _ = adapt("naive")
    m, poses, _ = adapt("naive", cfg=cfg, out=tmp_path)
    assert m["refine_levels"] == 2 and plain_m["refine_levels"] == 0
    np.testing.assert_allclose(m["loss_mean"], plain_m["loss_mean"], rtol=1e-6)
    np.testing.assert_allclose(m["update_norm"], plain_m["update_norm"], rtol=1e-5)
    assert len(poses) == FRAMES and np.all(np.isfinite(poses))
    assert np.abs(poses - plain_poses).max() > 1e-6
    # the refinement's float32 rotations are written on SO(3) (`se3.nearest_rigid`), not off it
    R = poses[:, :3, :3]
    np.testing.assert_allclose(np.swapaxes(R, 1, 2) @ R, np.broadcast_to(np.eye(3), R.shape), atol=1e-12)


def test_refinement_at_stride_one_refines_the_pairs_each_window_writes(adapt, tmp_path):
    """At stride 1 the first window writes all N - 1 pairs and refines them all; later windows
    refine only their newest pair (one `lax.scan` over the pairs, each refined or passed). Every frame gets a finite
    pose, and the refined poses differ from the unrefined ones from the first pair on."""
    plain_cfg = config.override(CFG, ["adapt.stride=1"])
    cfg = config.override(plain_cfg, ["adapt.refine_levels=1", "adapt.refine_iters=2"])
    _, plain, _ = adapt("none", cfg=plain_cfg)
    m, est, _ = adapt("none", cfg=cfg, out=tmp_path)
    assert est.shape == (FRAMES, 4, 4) and np.all(np.isfinite(est)) and m["stride"] == 1
    rel = np.linalg.inv(est[:-1]) @ est[1:]
    rel_plain = np.linalg.inv(plain[:-1]) @ plain[1:]
    changed = np.abs(rel - rel_plain).max(axis=(1, 2)) > 1e-7
    assert changed[0] and changed[-1], changed


def test_mirrored_refinement_changes_only_the_written_poses(adapt, tmp_path):
    """`adapt.refine_depth_flip` / `adapt.refine_mirror_pose` / `adapt.refine_far_weight` /
    `adapt.refine_tilt`: the refinement starts from the mirrored window's depth and pose blended
    in, weighs its pixels by their depth and estimates the depth's tilt; the losses are the
    refined run's without it, the poses differ and are finite."""
    plain_cfg = config.override(CFG, ["adapt.stride=1", "adapt.refine_levels=1", "adapt.refine_iters=2"])
    cfg = config.override(plain_cfg, ["adapt.refine_depth_flip=True", "adapt.refine_mirror_pose=True",
                                      "adapt.refine_far_weight=1.0", "adapt.refine_tilt=True"])
    plain_m, plain, _ = adapt("none", cfg=plain_cfg)
    m, est, _ = adapt("none", cfg=cfg, out=tmp_path)
    assert m["refine_depth_flip"] and m["refine_mirror_pose"] and not plain_m["refine_depth_flip"]
    assert m["refine_far_weight"] == 1.0 and plain_m["refine_far_weight"] == 0.0
    assert m["refine_tilt"] and m["refine_tilt_prior"] == 1e-6 and plain_m["refine_tilt_prior"] is None
    np.testing.assert_allclose(m["loss_mean"], plain_m["loss_mean"], rtol=1e-6)
    assert est.shape == plain.shape and np.all(np.isfinite(est))
    assert np.abs(est - plain).max() > 1e-6


def test_refine_outputs_refines_the_chosen_pairs_and_passes_the_others(world):
    """`refine_outputs(which=...)`: one `lax.scan` over the pairs refines those chosen, as the
    vmapped refinement of all pairs does, and passes the others through unchanged."""
    from jaxvo.meta.online import refine_outputs

    a = config.override(CFG, ["adapt.refine_levels=1", "adapt.refine_iters=3"]).adapt
    w = _window(world.seq, 0)
    p = N - 1
    rng = np.random.default_rng(1)
    out = {"T_prev_cur": jnp.asarray(np.tile(np.eye(4), (p, 1, 1)), jnp.float32).at[:, 2, 3].set(-0.1),
           "depth": jnp.asarray(rng.uniform(4.0, 9.0, (N, CFG.model.height, CFG.model.width)), jnp.float32)}
    every = np.asarray(refine_outputs(w, out, a)["T_prev_cur"])
    newest = np.asarray(jax.jit(lambda w, o: refine_outputs(w, o, a, which=jnp.arange(p) == p - 1))(w, out)["T_prev_cur"])
    assert np.abs(every - np.asarray(out["T_prev_cur"])).max(axis=(1, 2)).min() > 1e-6  # each pair moved
    np.testing.assert_array_equal(newest[:-1], np.asarray(out["T_prev_cur"])[:-1])
    np.testing.assert_allclose(newest[-1], every[-1], atol=1e-6)


def test_the_vehicle_motion_model_starts_and_holds_the_refinement_at_zero_lateral_translation(world):
    """`adapt.refine_lateral_zero = "on"`: the refinement starts from the network's poses with
    their lateral translation (camera x) set to zero and, with `refine_lateral` off, writes them
    with it zero; the other components are refined as without it, from the same start."""
    from jaxvo.meta.online import refine_outputs

    base = config.override(CFG, ["adapt.refine_levels=1", "adapt.refine_iters=3"]).adapt
    zero = dataclasses.replace(base, refine_lateral_zero="on")
    w = _window(world.seq, 0)
    p = N - 1
    rng = np.random.default_rng(2)
    T = jnp.asarray(np.tile(np.eye(4), (p, 1, 1)), jnp.float32).at[:, 2, 3].set(-0.1)
    depth = jnp.asarray(rng.uniform(4.0, 9.0, (N, CFG.model.height, CFG.model.width)), jnp.float32)
    sideways = {"T_prev_cur": T.at[:, 0, 3].set(0.05), "depth": depth}
    got = np.asarray(refine_outputs(w, sideways, zero)["T_prev_cur"])
    want = np.asarray(refine_outputs(w, {"T_prev_cur": T, "depth": depth}, base)["T_prev_cur"])
    kept = np.asarray(refine_outputs(w, sideways, base)["T_prev_cur"])
    np.testing.assert_array_equal(got[:, 0, 3], 0.0)
    np.testing.assert_allclose(got, want, atol=1e-6)
    np.testing.assert_allclose(kept[:, 0, 3], 0.05, atol=1e-6)  # without it, the network's is held


def test_the_vehicle_motion_model_of_kitti_layout_sequences_is_resolved_per_sequence(world, tmp_path):
    """`adapt.refine_lateral_zero = "kitti"` is "on" for a KITTI-layout sequence and "off" for
    the others (`for_sequence`); a step cannot be built before it is resolved, and
    `adapt_sequence` resolves it, recording what it ran, and writes steps without a sideways part."""
    from jaxvo.meta.online import for_sequence

    cfg = config.override(CFG, ["adapt.refine_levels=1", "adapt.refine_iters=2", "adapt.refine_lateral_zero=kitti"])
    assert for_sequence(cfg, "kitti").adapt.refine_lateral_zero == "on"
    assert {for_sequence(cfg, k).adapt.refine_lateral_zero for k in ("tum", "folder", "video")} == {"off"}
    plain = config.override(CFG, ["adapt.refine_levels=1"])
    assert for_sequence(plain, "kitti") is plain
    road = config.override(CFG, ["adapt.ground_attitude=kitti"])  # the road attitude filter resolves the same way
    assert for_sequence(road, "kitti").adapt.ground_attitude == "on"
    assert {for_sequence(road, k).adapt.ground_attitude for k in ("tum", "folder", "video")} == {"off"}
    with pytest.raises(ValueError, match="ground_attitude='kitti' depends on the sequence"):
        make_step(world.graphdef, road, online="none")
    with pytest.raises(ValueError, match="refine_lateral_zero='kitti' depends on the sequence"):
        make_step(world.graphdef, cfg, online="none")
    m = adapt_sequence(world.seq, cfg, world.graphdef, world.params, world.stats, online="none", out_dir=tmp_path,
                       progress=False)
    assert world.seq.kind == "kitti" and m["refine_lateral_zero"] == "on"
    rel = np.asarray(read_kitti(tmp_path / "poses_kitti.txt"))
    rel = np.linalg.inv(rel[:-1]) @ rel[1:]
    # The refinement holds its own lateral parameter at zero; what is left is its rotation's and
    # forward step's coupling through the start pose, a small part of the step.
    step = np.linalg.norm(rel[:, :3, 3], axis=1)
    assert np.all(np.abs(rel[:, 0, 3]) <= 0.05 * step + 1e-6), (rel[:, 0, 3], step)


GROUND = config.override(CFG, ["adapt.ground_attitude=on", "adapt.ground_gain=0.3"])


@pytest.fixture(scope="module")
def ground_run(world, steps, tmp_path_factory):
    """A naive run with the road attitude filter (`adapt.ground_attitude`), its frames' depths,
    and its output directory; the step is the plain one (the filter is on the host)."""
    out, depths = tmp_path_factory.mktemp("ground"), {}
    m = adapt_sequence(world.seq, GROUND, world.graphdef, world.params, world.stats, online="naive", out_dir=out,
                       step=steps("naive"), progress=False, depth_sink=lambda i, d: depths.__setitem__(i, d))
    return m, depths, out


def test_the_road_attitude_filter_changes_only_the_written_poses(adapt, world, ground_run):
    """`adapt.ground_attitude = "on"`: the poses are the plain run's chain held to the road normals
    of its own depths (`jaxvo.poses.ground.hold_trajectory`, frame by frame as the run writes
    them); the losses and updates are the plain run's; metrics.json records the filter."""
    from jaxvo.data.windows import scaled_K
    from jaxvo.poses.ground import ground_normal, hold_trajectory

    m, depths, out = ground_run
    plain_m, plain, _ = adapt("naive")
    assert sorted(depths) == list(range(FRAMES))
    K = scaled_K(world.seq.K, world.seq.image_size, depths[0].shape)
    normals = [ground_normal(depths[i], K) for i in range(FRAMES)]
    assert all(n is not None for n in normals)
    poses = read_kitti(out / "poses_kitti.txt")
    np.testing.assert_allclose(poses, hold_trajectory(plain, normals, 0.3), atol=1e-9)
    assert np.abs(poses - plain).max() > 1e-4
    np.testing.assert_allclose(poses[:, :3, 3], hold_trajectory(plain, normals, 0.3)[:, :3, 3], atol=1e-9)
    assert m["loss_mean"] == plain_m["loss_mean"] and m["update_norm"] == plain_m["update_norm"]
    assert (m["ground_attitude"], m["ground_gain"]) == ("on", 0.3)
    assert (plain_m["ground_attitude"], plain_m["ground_gain"]) == ("off", None)


def test_a_killed_run_with_the_road_attitude_filter_resumes_bit_for_bit(world, steps, ground_run, tmp_path):
    """The filter's world up is saved with the host state: a run killed after its first save
    resumes to the uninterrupted run's pose files byte for byte."""
    starts = window_starts(FRAMES, N, stride=S)
    newest = int(starts[3]) + N - 1

    def fail(i, img):
        if i == newest:
            raise RuntimeError("killed")
        return img

    def run(seq, **kw):
        return adapt_sequence(seq, GROUND, world.graphdef, world.params, world.stats, online="naive",
                              out_dir=tmp_path, step=steps("naive"), progress=False, checkpoint_every=2, **kw)

    with pytest.raises(RuntimeError, match="killed"):
        run(Altered(world.seq, fail))
    m = run(world.seq, resume=True)
    _, _, full_out = ground_run
    assert m["resumed_at"] == [2]
    for name in ("poses_kitti.txt", "poses_tum.txt"):
        assert (tmp_path / name).read_bytes() == (full_out / name).read_bytes(), name


def test_refined_poses_feed_back_as_the_next_windows_prior(world, steps):
    """`adapt.refine_distill` / `adapt.refine_warp`: after each window the state keeps that
    window's refined poses (the newest pair refined now, the older ones when they were newest);
    the next window, one frame on, gets the pairs it shares as its known prior, and the meta
    rule's D_i all of its pairs. The first window knows no prior, so its loss is the plain
    refined run's; a later one's differs. Traced once."""
    base = config.override(CFG, ["adapt.stride=1", "adapt.refine_levels=1", "adapt.refine_iters=2"])
    cfg = config.override(base, ["adapt.refine_distill=1.0", "adapt.refine_warp=True"])
    assert run_time_config(cfg).loss.lambda_p == 1.0 and run_time_config(cfg).loss.prior_warp
    step, plain = steps("meta", True, cfg), steps("meta", True, base)
    state = init_online_state(world.params, world.stats, cfg, online="meta")
    plain_state = init_online_state(world.params, world.stats, base, online="meta")
    assert "pose_prior" not in plain_state.prev and not np.any(state.prev["prior_known"])
    outs, losses, prev_buf = [], [], None
    for k in range(3):
        w = _window(world.seq, k)
        state, out = step(state, w)
        plain_state, plain_out = plain(plain_state, w)
        outs.append(np.asarray(out["T_prev_cur"]))
        losses.append((float(out["loss"]), float(plain_out["loss"])))
        buf = np.asarray(state.prev["pose_prior"][0])
        np.testing.assert_array_equal(np.asarray(state.prev["prior_known"]), 1.0)
        if k == 0:  # all pairs refined on the first window
            np.testing.assert_array_equal(buf, outs[0])
        else:  # the older pairs as refined when they were newest, the newest now
            np.testing.assert_array_equal(buf[:-1], prev_buf[1:])
            np.testing.assert_array_equal(buf[-1], outs[k][-1])
        np.testing.assert_array_equal(np.asarray(state.prev["images"]), np.asarray(w["images"]))  # D_i
        prev_buf = buf
    np.testing.assert_allclose(losses[0][0], losses[0][1], rtol=1e-6)  # nothing known yet
    assert abs(losses[2][0] - losses[2][1]) > 1e-7, losses


def test_refined_prior_on_d_i_leaves_the_current_window_to_the_networks_poses(world, steps):
    """`adapt.refine_prior_on=d_i`: only the meta rule's D_i gets the refined poses, so the naive
    rule, which has no D_i, learns exactly as without feedback; with "all" its window's older
    pair warps with its refined pose, and the updates differ."""
    base = config.override(CFG, ["adapt.stride=1", "adapt.refine_levels=1", "adapt.refine_iters=2"])
    d_i = config.override(base, ["adapt.refine_warp=True", "adapt.refine_prior_on=d_i"])
    every = config.override(base, ["adapt.refine_warp=True"])
    states = {c: init_online_state(world.params, world.stats, c, online="naive") for c in (base, d_i, every)}
    losses = {c: [] for c in states}
    for k in range(3):
        w = _window(world.seq, k)
        for c in states:
            states[c], out = steps("naive", False, c)(states[c], w)
            losses[c].append(float(out["loss"]))
    np.testing.assert_allclose(losses[d_i], losses[base], rtol=1e-6)
    np.testing.assert_allclose(losses[every][0], losses[base][0], rtol=1e-6)
    assert np.abs(np.subtract(losses[every][1:], losses[base][1:])).max() > 1e-5 * abs(losses[base][1])
    flat = lambda c: np.concatenate([np.ravel(x) for x in jax.tree.leaves(states[c].params)])
    np.testing.assert_allclose(flat(d_i), flat(base), rtol=1e-5, atol=1e-7)
    assert np.abs(flat(every) - flat(base)).max() > 1e-5
