"""The synthetic world: determinism, presets, exact depth, the cache and the CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

from jaxvo.cli import main
from jaxvo.data import open_sequence, synth

SIZE = (32, 96)


def test_same_seed_same_frames_other_seed_other_frames():
    a = synth.render_frame(synth.make_plan("town_dusk", "09", frames=6, size=SIZE, seed=1), 4)
    b = synth.render_frame(synth.make_plan("town_dusk", "09", frames=6, size=SIZE, seed=1), 4)
    c = synth.render_frame(synth.make_plan("town_dusk", "09", frames=6, size=SIZE, seed=2), 4)
    # PNG bytes may differ by 1 LSB across numpy builds: compare with a tolerance, not a hash.
    assert np.abs(a[0].astype(int) - b[0]).max() <= 1 and np.allclose(a[1], b[1])
    assert np.abs(a[0].astype(int) - c[0]).mean() > 5


@pytest.mark.parametrize("name", list(synth.PRESETS))
def test_every_preset_renders(name):
    plan = synth.make_plan(name, synth.PRESETS[name].seqs[0], frames=4, size=SIZE)
    rgb, depth = synth.render_frame(plan, 3)
    assert rgb.shape == SIZE + (3,) and rgb.dtype == np.uint8 and rgb.std() > 5
    assert depth.dtype == np.float32 and (depth > 0).mean() > 0.3


def test_weather_presets_share_geometry_and_differ_in_appearance():
    sunny = synth.make_plan("town_sunny", "09", frames=3, size=SIZE)
    fog = synth.make_plan("town_fog", "09", frames=3, size=SIZE)
    np.testing.assert_array_equal(sunny.T_w_cam, fog.T_w_cam)
    (a, da), (b, db) = synth.render_frame(sunny, 2), synth.render_frame(fog, 2)
    np.testing.assert_array_equal(da, db)
    assert np.abs(a.astype(int) - b).mean() > 10


def test_ground_depth_is_exact_at_the_first_frame():
    # Pose 0 is level at 1.65 m: ground pixels below the horizon have z = fy h / (v - cy).
    plan = synth.make_plan("town_sunny", "00", frames=2, size=(64, 208))
    _, depth = synth.render_frame(plan, 0)
    v = 63
    expected = plan.K[1, 1] * 1.65 / (v - plan.K[1, 2])
    row = depth[v]
    assert np.median(np.abs(row - expected)) < 1e-4


def test_changing_preset_changes_domain_part_way():
    plan = synth.make_plan("town_changing", "09", frames=90, size=SIZE)
    first, last = synth.render_frame(plan, 5)[0], synth.render_frame(plan, 85)[0]
    # sunny at the start, dusk (dark, warm) at the end.
    assert last.mean() < 0.8 * first.mean() and last[..., 0].mean() > last[..., 2].mean()


def test_tum_sequence_has_dropped_frames_and_offset_depth(tum_dir):
    seq = open_sequence(tum_dir)
    gaps = np.diff(seq.stamps)
    slots = np.round(gaps * 30)
    assert np.all(np.abs(gaps - slots / 30) < 2.5e-3)
    # 12 frames: one dropped Kinect frame (render.py: frames // 100 + 1), so exactly one gap of
    # two 1/30 s slots and the other 10 of one.
    assert sorted(slots.astype(int).tolist()) == [1] * 10 + [2]
    offs = seq.meta["depth_stamps"] - seq.stamps
    assert offs.min() >= 0 and offs.max() < 0.015


def test_fr2_desk_path_is_the_real_one():
    plan = synth.make_plan("room_fr2desk", "01", frames=30, size=SIZE)
    speed = np.linalg.norm(np.diff(plan.T_w_cam[:, :3, 3], axis=0), axis=1) * 30
    assert 0.01 < np.median(speed) < 1.0  # fr2/desk moves at ~0.2 m/s
    with pytest.raises(ValueError, match="too short"):
        synth.make_plan("room_fr2desk", "02", frames=5000, size=SIZE)


def test_ensure_dataset_renders_once(tmp_path):
    root = synth.ensure_dataset("town_fog", seqs=["09"], frames=4, size=SIZE, root=tmp_path, workers=1)
    assert root.name == f"town_fog-seed0-32x96-n4-r{synth.VERSION}"
    manifest = root / "sequences" / "09" / "synth.json"
    stamp = manifest.stat().st_mtime_ns
    assert synth.ensure_dataset("town_fog", seqs=["09"], frames=4, size=SIZE, root=tmp_path) == root
    assert manifest.stat().st_mtime_ns == stamp
    assert json.loads(manifest.read_text())["renderer_version"] == synth.VERSION
    assert not [p for p in root.iterdir() if p.name.startswith(".tmp")]
    assert open_sequence("09", data_root=root).num_frames == 4
    # A second process that found the sequence missing and rendered it meanwhile keeps the one
    # committed first (the first process may be reading it): nothing is deleted or replaced.
    from jaxvo.data.synth import generate

    marker = root / "sequences" / "09" / "reader-was-here"
    marker.write_text("")
    generate.write_sequence("town_fog", root, "09", frames=4, size=SIZE, workers=1, overwrite=True,
                            keep_complete=True)
    assert marker.exists() and manifest.stat().st_mtime_ns == stamp
    assert not [p for p in root.iterdir() if p.name.startswith(".tmp")]


def test_cli_synth_writes_and_refuses_to_overwrite(tmp_path, capsys):
    argv = ["synth", "--preset", "room_handheld", "--out", str(tmp_path), "--seq", "01", "--frames", "9", "--size", "32x96", "--quiet", "--workers", "2"]
    assert main(argv) == 0
    seq = open_sequence(tmp_path / "rgbd_dataset_synth_01")
    assert seq.num_frames == 9
    assert main(argv) == 2
    assert "already exists" in capsys.readouterr().err
    assert main(["synth", "--preset", "nope", "--out", str(tmp_path)]) == 2
    assert main(["synth", "--list-presets"]) == 0
