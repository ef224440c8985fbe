"""Online learning: the task loss, the naive (Eq. 2) and meta (Eq. 3) objectives."""

from jaxvo.meta.objective import inner_update, meta_loss, meta_value_and_grad, naive_loss, naive_value_and_grad
from jaxvo.meta.task import StreamState, Task, initial_state, task_loss

__all__ = ["StreamState", "Task", "initial_state", "inner_update", "meta_loss", "meta_value_and_grad", "naive_loss",
           "naive_value_and_grad", "task_loss"]
