"""A PyTorch reference of jaxvo's network, task loss and meta-steps, for `benchmarks/torch_reference.py`.

Benchmark code, not a second implementation for users: it mirrors jaxvo layer for layer so that
the two frameworks time the same computation (see the script's docstring for what differs).
"""
