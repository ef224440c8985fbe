"""bf16 against f32 convolutions on XLA:CPU (issue 14's bf16 lever): forward and gradient.

Times the `cpu` network's heaviest convolution shapes (64x208, B x N = 6 frames) as one
conv + ReLU layer, forward and value_and_grad wrt input and kernel, with f32 operands and with
bf16 operands (f32 parameters cast in the step, `preferred_element_type=f32` accumulation),
and a 2048^3 matmul in both for the machine's peak. Prints JSON lines.

    python benchmarks/bf16_conv.py --runs 5
"""

from __future__ import annotations

import argparse
import json
import time

import jax
import jax.numpy as jnp
import numpy as np

from jaxvo.runtime import machine

SHAPES = [  # (H, W, cin, cout, kernel, stride): the cpu encoders' first levels and a decoder level
    (64, 208, 3, 8, 7, 2),
    (32, 104, 8, 8, 7, 1),
    (32, 104, 8, 16, 5, 2),
    (16, 52, 16, 16, 5, 1),
    (32, 104, 24, 8, 3, 1),
]


def _time(f, *args, runs):
    out = f(*args)
    jax.block_until_ready(out)
    ts = []
    for _ in range(runs):
        t0 = time.perf_counter()
        jax.block_until_ready(f(*args))
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def conv_layer(dtype, stride: int):
    """`sum(relu(conv(x, k))^2)` with operands in `dtype` and f32 accumulation."""
    def f(x, k):
        y = jax.lax.conv_general_dilated(x.astype(dtype), k.astype(dtype), (stride, stride), "SAME",
                                         dimension_numbers=("NHWC", "HWIO", "NHWC"),
                                         preferred_element_type=jnp.float32)
        return jnp.sum(jax.nn.relu(y) ** 2)
    return f


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--batch", type=int, default=6, help="B x N frames folded into the batch (default 6)")
    args = p.parse_args()
    head = {"bench": "bf16_conv", "machine": machine(), "jax": jax.__version__, "backend": jax.default_backend()}
    key = jax.random.PRNGKey(0)
    a = jax.random.normal(key, (2048, 2048), jnp.float32)
    for dtype in (jnp.float32, jnp.bfloat16):
        mm = jax.jit(lambda x, y: jnp.matmul(x.astype(dtype), y.astype(dtype), preferred_element_type=jnp.float32))
        t = _time(mm, a, a, runs=args.runs)
        print(json.dumps({**head, "op": "matmul_2048", "dtype": jnp.dtype(dtype).name, "median_s": t,
                          "gflops": 2 * 2048**3 / t / 1e9}), flush=True)
    for h, w, cin, cout, kernel, s in SHAPES:
        x = jax.random.uniform(key, (args.batch, h, w, cin))
        k = jax.random.normal(key, (kernel, kernel, cin, cout)) * 0.1
        flops = 2 * args.batch * (-(-h // s)) * (-(-w // s)) * cout * cin * kernel * kernel
        res = {}
        for dtype in (jnp.float32, jnp.bfloat16):
            f = conv_layer(dtype, s)
            fwd = _time(jax.jit(f), x, k, runs=args.runs)
            grad = _time(jax.jit(jax.value_and_grad(f, argnums=(0, 1))), x, k, runs=args.runs)
            name = jnp.dtype(dtype).name
            res[name] = (fwd, grad)
            print(json.dumps({**head, "op": "conv", "shape": [args.batch, h, w, cin, cout, kernel, s], "dtype": name,
                              "fwd_s": fwd, "grad_s": grad, "fwd_gflops": flops / fwd / 1e9,
                              "grad_gflops": 3 * flops / grad / 1e9}), flush=True)
        print(json.dumps({**head, "op": "conv_ratio", "shape": [args.batch, h, w, cin, cout, kernel, s],
                          "bf16_over_f32_fwd": res["bfloat16"][0] / res["float32"][0],
                          "bf16_over_f32_grad": res["bfloat16"][1] / res["float32"][1]}), flush=True)


if __name__ == "__main__":
    main()
