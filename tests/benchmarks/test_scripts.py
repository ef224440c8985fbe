"""The benchmark scripts run end to end and print well-formed JSON lines (a one-level network at
16x32 without MaskNet or ConvLSTM, so that each step compiles in seconds); their FLOP counter
matches hand counts."""

import importlib.util
import json
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import pytest

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"
MICRO = '''
import dataclasses
from jaxvo import config

def get_config():
    t = config.tiny()
    return dataclasses.replace(t, name="micro", loss=dataclasses.replace(t.loss, use_mask=False), model=dataclasses.replace(
        t.model, height=16, width=32, window_len=3, depth_channels=(2,), depth_kernels=(3,), pose_channels=(2,),
        pose_kernels=(3,), pose_hidden=2, mask_channels=(2,), mask_kernels=(3,), num_scales=1, conv_lstm=False))
'''


def _load(name):
    sys.path.insert(0, str(BENCH))
    spec = importlib.util.spec_from_file_location(f"bench_{name}", BENCH / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def micro(tmp_path_factory):
    path = tmp_path_factory.mktemp("cfg") / "micro.py"
    path.write_text(MICRO)
    return str(path)


def test_fma_flops_counts_convs_matmuls_and_scan_lengths():
    mg = _load("meta_grad")
    x, w = jnp.ones((2, 8, 12, 5)), jnp.ones((3, 3, 5, 7))
    conv = lambda x, w: jax.lax.conv_general_dilated(x, w, (2, 2), "SAME", dimension_numbers=("NHWC", "HWIO", "NHWC"))
    fwd = 2 * (2 * 4 * 6 * 7) * (5 * 9)
    assert mg.fma_flops(jax.make_jaxpr(conv)(x, w).jaxpr) == fwd
    r = jnp.ones((2, 4, 6, 7))
    grad = jax.grad(lambda x, w: jnp.sum(conv(x, w) * r), argnums=(0, 1))
    assert mg.fma_flops(jax.make_jaxpr(grad)(x, w).jaxpr) == pytest.approx(3 * fwd)  # forward, d/dx, d/dw
    a, m = jnp.ones((4, 3)), jnp.ones((3, 3))
    scan = lambda a, m: jax.lax.scan(lambda c, xi: (c @ m + xi, None), a[0], a)[0]
    assert mg.fma_flops(jax.make_jaxpr(scan)(a, m).jaxpr) == 4 * 2 * 3 * 3


def test_online_fps_prints_one_single_trace_row_per_run(micro, tmp_path, capsys):
    rows = _load("online_fps").main(["--config", micro, "--windows", "3", "--sizes", "16x32", "--modes", "none",
                                     "--frames", "8", "--cache", str(tmp_path / "synth"), "--out", str(tmp_path / "r.jsonl")])
    (row,) = rows
    assert row["bench"] == "online_fps" and row["traces"] == 1 and isinstance(row["flat"], bool) and row["frames"] == 8 and row["fps"] > 0
    assert (row["height"], row["width"], row["window_len"]) == (16, 32, 3) and "jax" in row
    assert json.loads((tmp_path / "r.jsonl").read_text()) == json.loads(capsys.readouterr().out.strip())


def test_meta_grad_prints_peak_step_and_bwd_rows(micro, tmp_path, capsys):
    _load("meta_grad").main(["--config", micro, "--steps", "forward,train", "--runs", "2", "--peak-size", "256",
                             "--cache", str(tmp_path / "synth")])
    rows = [json.loads(l) for l in capsys.readouterr().out.splitlines()]
    assert [r.get("step", r["bench"]) for r in rows] == ["fma_peak", "forward", "train", "bwd"]
    assert all(r["gflops_fma"] > 0 and r["gflops_xla"] > 0 for r in rows[1:])
    assert rows[0]["gflop_s"] > 0 and rows[1]["xla_temp_mb"] >= 0 and rows[1]["height"] == 16
    fwd, train = rows[1]["kernels"], rows[2]["kernels"]
    assert fwd["convolution"] > 0 and train["convolution"] > fwd["convolution"]  # the backward's convolutions
    assert sum(train.values()) > sum(fwd.values())


def test_pretrain_throughput_summary_by_hand():
    """Steps 1-2 warm up; steps 3-6 at 0, 0.5, 1.5, 2.0 s: 3 gaps in 2 s, waits of steps 4-6."""
    rows = [{"step": s, "loss": 1.0, "time": t, "data_wait_s": w}
            for s, t, w in [(1, -9.0, 5.0), (2, -1.0, 0.1), (3, 0.0, 0.9), (4, 0.5, 0.1), (5, 1.5, 0.3), (6, 2.0, 0.0)]]
    rows.insert(3, {"step": 3, "val": {"t_err": 1.0}})  # a validation row is not a step
    s = _load("pretrain_throughput").summarise(rows, warmup=2, frames_per_step=8)
    assert s["steps_timed"] == 3
    assert s["steps_per_s"] == pytest.approx(1.5) and s["frames_per_s"] == pytest.approx(12.0)
    assert s["step_ms"] == pytest.approx(500.0) and s["data_wait_ms"] == pytest.approx(100.0)
    assert s["idle_fraction"] == pytest.approx(0.4 / 2.0)


def test_memory_estimate_sizes_a_step_without_running_it(micro, tmp_path, capsys):
    rows = _load("memory_estimate").main(["--config", micro, "--batch", "2", "--steps", "forward", "--remat", "encoders",
                                          "--budgets-gb", "1e-9,24", "--out", str(tmp_path / "m.jsonl")])
    (row,) = rows
    assert row["bench"] == "memory_estimate" and row["remat"] == "encoders" and row["batch"] == 2 and "jax" in row
    assert row["args_mb"] > 0 and row["step_mb"] == pytest.approx(row["temp_mb"] + row["args_mb"] + row["out_mb"], abs=2e-3)
    assert row["total_mb"] == pytest.approx(row["step_mb"] + row["train_state_mb"], abs=2e-3)
    assert row["train_state_mb"] == pytest.approx(3 * row["params"] * 4 / 2**20, abs=1e-3)
    assert row["fits"] == {"1e-09GB": False, "24GB": True}
    assert json.loads((tmp_path / "m.jsonl").read_text()) == json.loads(capsys.readouterr().out.strip())


def test_cache_start_runs_adapt_cold_then_warm_from_one_cache(micro, tmp_path):
    from jaxvo import model_io, records
    from jaxvo.config import load_config
    from jaxvo.nets import model

    cfg = load_config(micro)
    graphdef, params, stats = model.init(jax.random.PRNGKey(0), cfg.model)
    ckpt = model_io.save(tmp_path / "micro.npz", model_io.Pretrained(cfg, graphdef, params, stats, 0), records.record(cfg))
    rows = _load("cache_start").main(["--ckpt", str(ckpt), "--modes", "naive", "--frames", "8"])
    assert [(r["mode"], r["cache"]) for r in rows] == [("naive", "cold"), ("naive", "warm")]
    cold, warm = rows
    # The cold process wrote the step to the cache; the warm one found it there and added nothing.
    assert cold["cache_files"] > 0 and warm["cache_files"] == cold["cache_files"]
    assert cold["aot_files"] >= 1 and warm["aot_files"] == cold["aot_files"]  # the step, loaded
    assert all(r["compile_s"] >= 0 and r["step_ms"] > 0 and r["shape"] == "16x32, N = 3" for r in rows)


def test_op_profile_classes_and_counts_the_convolutions_of_a_gradient():
    """Two convolutions (stride 1, stride 2) and their gradient: every HLO convolution gets its
    class, and each class's FLOPs match the hand count (forward = input gradient = weight gradient)."""
    op = _load("op_profile")
    dn = ("NHWC", "HWIO", "NHWC")

    def f(x, w1, w2):
        y = jnp.tanh(jax.lax.conv_general_dilated(x, w1, (1, 1), "SAME", dimension_numbers=dn))
        return jnp.sum(jnp.tanh(jax.lax.conv_general_dilated(y, w2, (2, 2), "SAME", dimension_numbers=dn)) ** 2)

    x, w1, w2 = jnp.ones((1, 16, 24, 4)), jnp.full((3, 3, 4, 8), 0.1), jnp.full((3, 3, 8, 8), 0.1)
    text = jax.jit(jax.grad(f, argnums=(0, 1, 2))).lower(x, w1, w2).compile().as_text()
    by_class: dict = {}
    for i in op.hlo_classes(text).values():
        if i["flops"]:
            by_class[i["cls"]] = by_class.get(i["cls"], 0.0) + i["flops"]
    fwd1, fwd2 = 2 * 16 * 24 * 8 * 4 * 9, 2 * 8 * 12 * 8 * 8 * 9
    assert by_class["conv fwd"] == pytest.approx(fwd1 + fwd2)
    assert by_class["conv wgrad"] == pytest.approx(fwd1 + fwd2)
    assert by_class.get("conv dgrad", 0.0) + by_class.get("conv dgrad strided", 0.0) == pytest.approx(fwd1 + fwd2)
    assert set(by_class) <= {"conv fwd", "conv dgrad", "conv dgrad strided", "conv wgrad"}


def test_op_profile_attributes_the_profiled_step_to_classes(micro, tmp_path, capsys):
    rows = _load("op_profile").main(["--config", micro, "--step", "train", "--runs", "2", "--top", "3",
                                     "--peak-size", "256", "--cache", str(tmp_path / "synth")])
    classes = [r for r in rows if r["bench"] == "op_profile_class"]
    (summary,) = [r for r in rows if r["bench"] == "op_profile"]
    assert len([r for r in rows if r["bench"] == "op_profile_op"]) == 3
    assert {"conv fwd", "conv wgrad", "elementwise"} <= {r["class"] for r in classes}
    assert sum(r["share"] for r in classes) == pytest.approx(1.0, abs=1e-3)
    assert summary["thunk_ms"] > 0 and summary["unmatched_ms"] == 0 and summary["limiting_class"] in {r["class"] for r in classes}
    assert len(capsys.readouterr().out.splitlines()) == len(rows)


def test_refine_compile_prints_one_row_per_spelling(tmp_path):
    """benchmarks/refine_compile.py: one row per spelling, each from a fresh process, with the
    compile split, the call times, the machine and the versions."""
    path = tmp_path / "refine.py"
    path.write_text(MICRO.replace("pose_kernels=(3,),", "pose_kernels=(3,),").replace(
        "    return dataclasses.replace(t, name=\"micro\",",
        "    t = dataclasses.replace(t, adapt=dataclasses.replace(t.adapt, refine_levels=1, refine_iters=2, stride=1))\n"
        "    return dataclasses.replace(t, name=\"micro\","))
    rows = _load("refine_compile").main(["--config", str(path), "--calls", "2", "--out", str(tmp_path / "r.jsonl")])
    assert [r["spelling"] for r in rows] == ["scan", "cond"]
    for r in rows:
        assert r["bench"] == "refine_compile" and r["stride"] == 1 and r["levels"] == 1
        assert r["xla_compile_s"] > 0 and r["first_ms"] > 0 and r["later_ms"] > 0 and r["jax"] and r["machine"]
    assert len((tmp_path / "r.jsonl").read_text().splitlines()) == 2


def test_parallel_compile_prints_one_row_per_way(tmp_path):
    """benchmarks/parallel_compile.py: the online meta step and its refinement compiled as two
    programs in turn and at once (`full`, the one program, is `jaxvo adapt`'s), each in a fresh
    process, with their seconds and the CPU used."""
    path = tmp_path / "refine.py"
    path.write_text(MICRO.replace(
        "    return dataclasses.replace(t, name=\"micro\",",
        "    t = dataclasses.replace(t, adapt=dataclasses.replace(t.adapt, refine_levels=1, refine_iters=2, stride=1))\n"
        "    return dataclasses.replace(t, name=\"micro\","))
    rows = _load("parallel_compile").main(["--config", str(path), "--ways", "seq,par", "--out", str(tmp_path / "r.jsonl")])
    assert [r["way"] for r in rows] == ["seq", "par"]
    assert all(r["step_s"] > 0 and r["refine_s"] > 0 for r in rows)
    for r in rows:
        assert r["bench"] == "parallel_compile" and r["levels"] == 1 and r["wall_s"] > 0 and r["cpu_s"] > 0
        assert r["jax"] and r["machine"]
    assert len((tmp_path / "r.jsonl").read_text().splitlines()) == 2
