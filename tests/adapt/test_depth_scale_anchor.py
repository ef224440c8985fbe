"""`adapt.depth_scale_anchor` end to end: the reference the run steps beside it is the frozen
run's depth, frame for frame, and a frozen run is unchanged by it; the anchored meta run writes a pose per frame and records its
weight; and a killed anchored run resumes (its reference's state with it) to the uninterrupted
poses, bit for bit. The micro network and world of tests/adapt/test_online.py."""

import dataclasses
import types

import jax
import numpy as np
import pytest

from jaxvo import config
from jaxvo.data import open_sequence, stream_windows, window_starts
from jaxvo.data.synth import ensure_dataset
from jaxvo.eval import read_kitti
from jaxvo.meta.online import make_step
from jaxvo.meta.task import log_scale
from jaxvo.nets import model
from jaxvo.run.adapt import _Reference, _step_input, adapt_sequence

CFG = dataclasses.replace(config.micro(), name="tiny-micro")
ANCHORED = config.override(CFG, ["adapt.depth_scale_anchor=1.0", "adapt.lr=0.05", "meta.inner_lr=0.05"])
FRAMES = 12
N = CFG.model.window_len
S = config.adapt_stride(CFG)


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    root = ensure_dataset("town_fog", seqs=["09"], frames=FRAMES, size=(CFG.model.height, CFG.model.width),
                          seed=0, root=tmp_path_factory.mktemp("synth"), workers=1)
    graphdef, params, stats = model.init(jax.random.PRNGKey(0), CFG.model)
    return types.SimpleNamespace(seq=open_sequence("09", data_root=root), graphdef=graphdef, params=params,
                                 stats=stats, step=make_step(graphdef, ANCHORED, online="meta", first_order=True))


def test_the_reference_is_the_frozen_runs_depth_of_each_frame(world, tmp_path):
    depths = {}
    adapt_sequence(world.seq, CFG, world.graphdef, world.params, world.stats, online="none", out_dir=tmp_path / "plain",
                   progress=False, depth_sink=lambda i, d: depths.__setitem__(i, d))
    # a frozen run learns nothing from the pull: the anchored config runs it without a reference
    m = adapt_sequence(world.seq, ANCHORED, world.graphdef, world.params, world.stats, online="none",
                       out_dir=tmp_path / "anchored", progress=False)
    assert m["depth_scale_anchor"] is None
    assert (tmp_path / "anchored" / "poses_kitti.txt").read_bytes() == (tmp_path / "plain" / "poses_kitti.txt").read_bytes()
    ref = _Reference(world.graphdef, ANCHORED, world.params, world.stats)
    seen = {}
    for k, win in enumerate(stream_windows(world.seq, N, size=(CFG.model.height, CFG.model.width), stride=S)):
        r = np.asarray(ref(_step_input(win)))[0]
        for j in range(0 if k == 0 else N - S, N):  # the frames this window gives a frozen run
            seen[int(win["indices"][j])] = r[j]
    covered = list(range(int(window_starts(FRAMES, N, stride=S)[-1]) + N))  # (the tail's frame is the run's own)
    assert sorted(depths) == list(range(FRAMES)) and sorted(seen) == covered
    want = [float(log_scale(depths[i][None, None, ..., None])[0, 0]) for i in covered]
    np.testing.assert_allclose([seen[i] for i in covered], want, rtol=1e-6, atol=1e-6)


def test_an_anchored_run_records_its_weight_and_resumes_bit_for_bit(world, tmp_path):
    def run(seq, out, **kw):
        return adapt_sequence(seq, ANCHORED, world.graphdef, world.params, world.stats, online="meta",
                              first_order=True, out_dir=out, step=world.step, progress=False, **kw)

    full = run(world.seq, tmp_path / "full")
    assert full["depth_scale_anchor"] == 1.0 and full["frames"] == FRAMES and full["nonfinite_skips"] == 0
    assert len(read_kitti(tmp_path / "full" / "poses_kitti.txt")) == FRAMES
    starts = window_starts(FRAMES, N, stride=S)
    newest = int(starts[3]) + N - 1  # the fourth window never completes; the save after two stands

    class Killed:
        def __getattr__(self, name):
            return getattr(world.seq, name)

        def load_image(self, i):
            if i == newest:
                raise RuntimeError("killed")
            return world.seq.load_image(i)

    with pytest.raises(RuntimeError, match="killed"):
        run(Killed(), tmp_path / "cut", checkpoint_every=2)
    m = run(world.seq, tmp_path / "cut", checkpoint_every=2, resume=True)
    assert m["resumed_at"] == [2]
    for name in ("poses_kitti.txt", "poses_tum.txt"):
        assert (tmp_path / "cut" / name).read_bytes() == (tmp_path / "full" / name).read_bytes(), name
    assert m["loss_mean"] == full["loss_mean"] and m["update_norm"] == full["update_norm"]
