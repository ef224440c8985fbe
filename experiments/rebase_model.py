"""Re-exports a model file under another config that differs only in run-time settings
(`jaxvo.model_io.rebase`).

The weights, source statistics and step are kept. The new config may differ from the file's in
its name and in `adapt.*` (online adaptation), and in `meta.inner_lr` when the model was
pretrained on the loss alone (`train.objective=naive` never reads alpha). Anything else would
describe a pretraining the weights did not have, and is refused with the differing fields.

    python experiments/rebase_model.py jaxvo/pretrained/mini_batch8_wide_jitter-town_sunny.npz \\
        configs/mini_batch8_wide_jitter_online.py jaxvo/pretrained/mini_batch8_wide_jitter_online-town_sunny.npz

made the shipped file from the one shipped before it (`git show 82171d0:jaxvo/pretrained/...`).
"""

import argparse

from jaxvo import config, model_io


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("src", help="model file (.npz)")
    p.add_argument("config", help="the new config (a preset name or a config file)")
    p.add_argument("dest", help="the new model file (.npz)")
    a = p.parse_args()
    print(model_io.rebase(a.src, config.load_config(a.config), a.dest))


if __name__ == "__main__":
    main()
