"""Online learning: the task loss, the naive (Eq. 2) and meta (Eq. 3) objectives."""

from jaxvo.meta.objective import meta_loss, meta_value_and_grad, naive_loss, naive_value_and_grad
from jaxvo.meta.task import StreamState, initial_state, task_loss

__all__ = ["StreamState", "initial_state", "meta_loss", "meta_value_and_grad", "naive_loss",
           "naive_value_and_grad", "task_loss"]
