"""The `mini_batch8_wide_jitter_online` config, the shipped model's: `configs/mini_batch8_wide_jitter.py`
with a larger run-time step on sliding windows: `adapt.lr = meta.inner_lr = 0.1`, `adapt.stride = 1`
(issue 12).

Pretraining is the same: the loss alone (`train.objective=naive`) reads neither rate nor the
run-time stride, so this config pretrains the same weights as `mini_batch8_wide_jitter`, and the
shipped file is that run with this config. Only online adaptation changes. The run-time SGD step
and the inner rate alpha stay equal, as in the paper (Eq. 3). With stride 1 consecutive windows
share N - 1 = 2 frames, so every pair is adapted on twice (stride 0, N - 1, adapts on it once).

Chosen with `experiments/online_rate.py` (one model, only its run-time settings change;
jaxvo/pretrained/README.md, "The run-time step"):
- first the step, at stride 0, on the target sequences 09 (rates 1e-3 to 1): 0.1 was the
  largest that kept the depth at its frozen quality (the file shipped 2026-12-21 had it);
- then the stride, on the same 09s: stride 1 at 0.1 is better than stride 0 at 0.1 on all three
  in both errors (and than stride 1 at 3e-2 on fog and photo).
The 10s, 12s and 13s took no part in either choice; on them 3e-2 at stride 1 turned out the
safer step on fog (fog 10: 12.0 % against 21.9 % at 0.1) and 0.1 the better one elsewhere.

Run (the shipped file, as shipped, on the 13s):
    python experiments/vo_quality.py --config configs/mini_batch8_wide_jitter_online.py --seeds 0 --seq 13 \
        --ckpt jaxvo/pretrained/mini_batch8_wide_jitter_online-town_sunny.npz
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8_wide_jitter.py"), "mini_batch8_wide_jitter_online",
                          ["adapt.lr=0.1", "meta.inner_lr=0.1", "adapt.stride=1"])
