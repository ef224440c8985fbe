"""The `mini_batch8_wide_jitter_online` config, the shipped model's: `configs/mini_batch8_wide_jitter.py`
with a run-time step 100x larger, `adapt.lr = meta.inner_lr = 0.1` (issue 12).

Pretraining is the same: the loss alone (`train.objective=naive`) reads neither rate, so this
config pretrains the same weights as `mini_batch8_wide_jitter`, and the shipped file is that run
with this config. Only online adaptation changes. The run-time SGD step and the inner rate alpha
stay equal, as in the paper (Eq. 3).

Chosen on the target sequences 09 (`experiments/online_rate.py`, one model, rates 3e-3 to 1):
- at lr = alpha = 1e-3 meta online is 0.98-1.07x frozen t_err on fog and photo 09;
- at 1e-1 it is 0.55x, 0.21x and 0.50x on fog, dusk and photo, with depth abs rel as frozen;
- at 3e-1 t_err is lower still on fog and dusk, but fog's depth abs rel rises from 0.35 to 0.52;
- at 1 the depth is lost (abs rel 0.9-1.0).

Checked on the held-out 10s and 12s (jaxvo/pretrained/README.md, "The run-time step"): meta
online is below the same-size classical baseline in both errors on 7 of the 9 sequences (not
dusk 12, nor dusk 10 in r_err), and at most 0.7x frozen t_err on 7 of 9 (not fog 10, fog 12).

Run (the shipped file, as shipped, on the 12s):
    python experiments/vo_quality.py --config configs/mini_batch8_wide_jitter_online.py --seeds 0 --seq 12 \
        --ckpt jaxvo/pretrained/mini_batch8_wide_jitter_online-town_sunny.npz
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8_wide_jitter.py"), "mini_batch8_wide_jitter_online",
                          ["adapt.lr=0.1", "meta.inner_lr=0.1"])
