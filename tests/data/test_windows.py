"""Windows, resizing with scaled intrinsics, seeded random batches and the prefetch thread."""

from __future__ import annotations

import numpy as np
import pytest

from jaxvo.data import consecutive_pairs, open_sequence, prefetch, random_windows, resize_image, scaled_K, stream_windows, window_starts
from jaxvo.data.camera import make_K


def test_scaled_intrinsics_follow_resized_pixel_centres():
    # A pixel-centre-exact test: resizing an image with a single bright pixel block by 2x (AREA)
    # moves the block centre by x' = (x + 0.5) s - 0.5, as K does.
    K = make_K(100.0, 80.0, 47.5, 31.5)
    K2 = scaled_K(K, (64, 96), (32, 48))
    np.testing.assert_allclose(K2, [[50, 0, 23.5], [0, 40, 15.5], [0, 0, 1]])
    img = np.zeros((64, 96, 3), np.uint8)
    img[30:34, 46:50] = 255  # centred on (47.5, 31.5), the principal point
    small = resize_image(img, (32, 48))[..., 0]
    ys, xs = np.nonzero(small > 0.5)
    assert (xs.mean(), ys.mean()) == (K2[0, 2], K2[1, 2])
    assert K2.dtype == np.float32


def test_resize_dtype_and_range():
    img = np.full((10, 20, 3), 255, np.uint8)
    out = resize_image(img, (20, 40))
    assert out.shape == (20, 40, 3) and out.dtype == np.float32 and out.max() == pytest.approx(1.0)


def test_window_starts_stride_and_step():
    assert window_starts(10, 3).tolist() == list(range(8))
    assert window_starts(10, 3, stride=2, step=2).tolist() == [0, 2, 4]
    assert window_starts(2, 3).tolist() == []


def test_stream_windows_are_consecutive_and_at_model_resolution(kitti_root):
    seq = open_sequence("00", data_root=kitti_root)
    wins = list(stream_windows(seq, 3, size=(16, 48), stride=2))
    assert len(wins) == 5
    assert wins[0]["images"].shape == (3, 16, 48, 3) and wins[0]["images"].dtype == np.float32
    assert wins[1]["indices"].tolist() == [2, 3, 4]
    np.testing.assert_array_equal(wins[0]["images"][2], wins[1]["images"][0])  # overlap frame
    np.testing.assert_allclose(wins[0]["K"], scaled_K(seq.K, seq.image_size, (16, 48)))
    pairs = list(consecutive_pairs(wins))
    assert len(pairs) == 4 and pairs[0][1] is wins[1]


def test_random_windows_are_seeded_and_resumable(kitti_root, tum_dir):
    seqs = [open_sequence("00", data_root=kitti_root), open_sequence(tum_dir)]
    take = lambda it, n: [next(it) for _ in range(n)]
    a = take(random_windows(seqs, 3, size=(16, 48), batch_size=4, seed=1), 6)
    b = take(random_windows(seqs, 3, size=(16, 48), batch_size=4, seed=1), 6)
    c = take(random_windows(seqs, 3, size=(16, 48), batch_size=4, seed=2), 6)
    assert a[0]["images"].shape == (4, 3, 16, 48, 3) and a[0]["K"].shape == (4, 3, 3) and a[0]["indices"].shape == (4, 3)
    assert all((x["indices"] == y["indices"]).all() and (x["seq"] == y["seq"]).all() for x, y in zip(a, b))
    assert any((x["indices"] != y["indices"]).any() or (x["seq"] != y["seq"]).any() for x, y in zip(a, c))
    assert {int(s) for x in a for s in x["seq"]} == {0, 1}  # both sequences drawn
    resumed = next(random_windows(seqs, 3, size=(16, 48), batch_size=4, seed=1, skip_batches=5))
    np.testing.assert_array_equal(resumed["indices"], a[5]["indices"])  # crosses an epoch boundary
    K_of = {int(s): k for x in a for s, k in zip(x["seq"], x["K"])}
    np.testing.assert_allclose(K_of[1], scaled_K(seqs[1].K, seqs[1].image_size, (16, 48)))


def test_random_windows_too_few_frames():
    class Tiny:
        num_frames = 2

    with pytest.raises(ValueError, match="fewer than batch_size"):
        next(random_windows([Tiny()], 3, size=(8, 8), batch_size=1))


def test_prefetch_preserves_order_and_reraises():
    assert list(prefetch(iter(range(50)), buffer=3)) == list(range(50))

    def boom():
        yield 1
        raise RuntimeError("decoder failed")

    it = prefetch(boom())
    assert next(it) == 1
    with pytest.raises(RuntimeError, match="decoder failed"):
        next(it)


def test_prefetch_close_stops_the_producer():
    def endless():
        i = 0
        while True:
            yield i
            i += 1

    with prefetch(endless(), buffer=2) as it:
        assert [next(it) for _ in range(5)] == [0, 1, 2, 3, 4]
    assert not it._thread.is_alive()
