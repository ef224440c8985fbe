"""Pretraining (docs/pretrain.md).

    state.py       TrainState(params, opt_state, source_stats, step, key), create, abstract
    optim.py       the paper's Adam with coupled L2 decay and halving rates
    pretrain.py    step_fn / train_step (the jit site) and the resumable pretrain loop
    parallel.py    Mesh('data'), replicated state, split batches, jax.distributed
    checkpoint.py  the Orbax wrapper that saves and restores TrainState (models: model_io.py)
    logging.py     metrics.jsonl and the progress bar
"""
